"""The README's Python examples print what the README shows: every ```python block followed
directly by a ```text block is run (in a scratch directory holding the README's small
`design.toml`) and its standard output compared with the block."""

import pathlib
import re
import subprocess
import sys

from conftest import ROOT

README = (ROOT / "README.md").read_text()


def blocks():
    """(code, expected output) of every python block followed by a text block."""
    pairs = re.findall(r"```python\n(.*?)```\n\n```text\n(.*?)```", README, flags=re.S)
    assert len(pairs) >= 2, "the README's Python examples with their output"
    return pairs


def small_design_toml():
    start = README.index("A small problem that runs in a moment")
    m = re.compile(r"```toml\n(.*?)```", re.S).search(README, start)
    return m.group(1)


def test_every_python_example_prints_what_the_readme_shows(tmp_path):
    (tmp_path / "design.toml").write_text(small_design_toml())
    for k, (code, expected) in enumerate(blocks()):
        script = tmp_path / f"example_{k}.py"
        script.write_text(code)
        p = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                           text=True, timeout=600)
        assert p.returncode == 0, p.stderr
        assert p.stdout == expected, (code, p.stdout, expected)
