"""Control core: fractional operators, RBF estimator, sliding-mode laws, references, bounds.

Pure numpy/scipy.

Its place in the layering: docs/architecture.md (checked by test/test_layering.py).
"""
