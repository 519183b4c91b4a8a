"""Benchmarks: Pinocchio vs armdyn-generated regressors (see README.md)."""
