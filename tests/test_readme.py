"""The README's two opening commands are the ones CI and users run."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```(?:bash|sh)\n(.*?)```", text, flags=re.S)
    return [line for b in blocks[:2] for line in b.splitlines() if line and line[0] != "#"]


def test_readme_opens_with_a_main_command_and_a_test_command():
    main, test = _commands()[:2]
    assert "mjxcpg " in main and "pip install" in main
    assert "pytest" in test and "pip install" in test


def test_ci_runs_the_readme_test_command_verbatim():
    test = _commands()[1]
    ci = (ROOT / ".ci" / "run").read_text()
    # CI adds -q to pip for a quieter log; everything else is the README's line
    assert test.replace("pip install -e", "pip install -q -e") in ci.splitlines()


def test_readme_is_a_front_page_of_at_most_250_lines():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    # generated blocks live in the docs pages, not on the front page
    assert "<!-- make_docs:" not in text


def test_readme_and_docs_links_resolve():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    missing = []
    for page in pages:
        for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
            path = target.split("#", 1)[0]
            if path and not target.startswith(("http://", "https://")):
                if not (page.parent / path).exists():
                    missing.append(f"{page.name}: {target}")
    assert missing == []
