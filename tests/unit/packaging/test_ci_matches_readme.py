"""CI must run exactly the README's test command, and nothing hidden beside it."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]


def readme_test_command() -> str:
    text = (ROOT / "README.md").read_text()
    section = text.split("Install everything and run the tests:", 1)[1]
    return re.search(r"```bash\n(.+?)\n```", section, re.S).group(1).strip()


def test_ci_runs_the_readme_test_command():
    ci_lines = [
        line.strip()
        for line in (ROOT / ".ci" / "run").read_text().splitlines()
        if line.strip() and not line.startswith("#") and not line.startswith(("set ", "cd "))
    ]
    assert ci_lines == [readme_test_command()]
