"""Readers of real datasets' releases (the WildHOI release), each a producer of the input contract of
:mod:`hoi.tables`. Pickles go through :func:`hoi.io.safe_pickle.safe_load_pickle`."""
