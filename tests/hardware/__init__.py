"""Tests of joinjax.hardware: the adapters against test doubles of the SDKs, execution, safety."""
