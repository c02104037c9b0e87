"""The API reference (docs/api/*.rst) lists every public name of the packages it documents.

A name in a package's ``__all__`` appears on its page: in an autosummary or autodata entry, or,
for an alias of a class documented elsewhere, as ````ffs.package.Name````.
"""
import importlib
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGES = {"ffs.theory": "theory", "ffs.flow": "flow", "ffs.kinetic": "kinetic", "ffs.particles": "particles",
         "ffs.particles.engine": "engine"}


@pytest.mark.parametrize("module", sorted(PAGES))
def test_every_public_name_is_on_its_page(module):
    text = (ROOT / "docs" / "api" / f"{PAGES[module]}.rst").read_text()
    assert f".. automodule:: {module}\n" in text
    missing = [name for name in importlib.import_module(module).__all__
               if not re.search(rf"^   {name}$|^\.\. autodata:: {name}$|``{re.escape(module)}\.{name}``", text, re.M)]
    assert not missing, f"docs/api/{PAGES[module]}.rst lacks {missing}"
