"""Tests of joinjax.robot: the adapters against test doubles of the SDKs, execution, safety."""
