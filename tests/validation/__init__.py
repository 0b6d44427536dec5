"""Validation tests: the model against independent references (docs/validation.md).

A package (with this file) so that these test modules cannot collide by basename with test
files elsewhere under tests/.
"""
