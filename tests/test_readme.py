"""README's quickstart holds exactly its two commands (its Python examples run in
``tests/acceptance/test_readme_examples.py``)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_has_two_quickstart_commands():
    text = README.read_text()
    quick = text.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    commands = re.findall(r"```bash\n(.*?)```", quick, flags=re.S)
    assert [c.strip() for c in commands] == [
        "pip install -e . && masmpc run benchmark76-acrosswind",
        "pip install -e '.[test]' && pytest -q",
    ]
