"""Benchmarks: the cases of ``workbench bench`` and the peer implementations they compare with."""
