"""Every Python example of docs/python.md runs as written, each in a fresh
process of its own in an empty directory."""

import pathlib
import re
import subprocess
import sys

import pytest

PAGE = pathlib.Path(__file__).resolve().parents[2] / "docs" / "python.md"


def examples():
    """The page's ```python blocks, with the heading each falls under."""
    if not PAGE.exists():
        return []
    found, heading = [], ""
    for part in re.split(r"(^## [^\n]*$|^```python\n.*?^```$)", PAGE.read_text(),
                         flags=re.M | re.S):
        if part.startswith("## "):
            heading = part[3:].strip()
        elif part.startswith("```python"):
            found.append(pytest.param(part[len("```python\n"):-3], id=heading))
    return found


@pytest.mark.parametrize("code", examples())
def test_the_example_runs(scratch, code):
    done = subprocess.run([sys.executable, "-c", code], cwd=scratch, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr


def test_the_page_has_its_examples():
    if not PAGE.exists():
        pytest.skip("docs/python.md is not beside this checkout's tests")
    assert len(examples()) >= 8
