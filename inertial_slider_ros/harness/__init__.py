"""Processes and recorders shared by the demo, the benchmarks and the tests."""
