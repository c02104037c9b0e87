"""The examples in the docstrings of ffs.theory run and print what they say."""
import doctest
import importlib
import pkgutil

import pytest

import ffs.theory

MODULES = sorted(m.name for m in pkgutil.iter_modules(ffs.theory.__path__, "ffs.theory."))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
