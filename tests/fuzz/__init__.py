"""Fuzzing of every target: atheris (``fuzz.cover``) over the property in ``fuzz.harness``,
the bounded CI slice (``test_fuzz_readers``) and the regression corpus (``corpus/``)."""
