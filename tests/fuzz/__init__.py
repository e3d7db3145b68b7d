"""Fuzzing of every reader: a mutation engine seeded from the real game files (``engine``),
the bounded CI slice (``test_fuzz_readers``) and the regression corpus (``corpus/``)."""
