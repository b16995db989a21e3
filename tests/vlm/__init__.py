"""Tests of joinjax.vlm (Phase 1 annotation)."""
