"""Data readers and safe loaders for files the project did not write."""

from hoi.data.safe_pickle import UnsafePickleError, safe_load_pickle

__all__ = ["UnsafePickleError", "safe_load_pickle"]
