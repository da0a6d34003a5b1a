"""The README and docs/ describe the project as it is: commands that exist, files that exist, one page per layer."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import click
import pytest
from test_architecture import LAYERS

from dexshare.cli import main

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
PAGES = [README, ROOT / "CHANGELOG.md", *sorted(DOCS.glob("*.md"))]


def _bash_blocks(text: str) -> list[str]:
    return re.findall(r"```bash\n(.*?)```", text, flags=re.S)


def _command_lines(text: str) -> list[str]:
    """`dexshare ...` lines of the bash blocks (continuations joined, comments dropped) and of inline code."""
    lines = []
    for block in _bash_blocks(text):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split(" #")[0].strip()
            if line.startswith("dexshare "):
                lines.append(line)
    lines += [m for m in re.findall(r"`(dexshare [^`]+)`", text)]
    return lines


def _check_command(tokens: list[str], where: str) -> None:
    """The sub-commands named exist and every --option is one of theirs; placeholders (NAME, ...) are skipped."""
    ctx = click.Context(main)
    cmd: click.Command = main
    path = ["dexshare"]
    rest = [t.strip("[]") for t in tokens[1:]]
    while isinstance(cmd, click.Group) and rest:
        name = rest[0]
        if not re.fullmatch(r"[a-z][a-z-]*", name):
            return  # a placeholder such as NAME or <command>
        sub = cmd.get_command(ctx, name)
        assert sub is not None, f"{where}: `{' '.join(path)} {name}` is not a command ({cmd.list_commands(ctx)})"
        cmd, path, rest = sub, [*path, name], rest[1:]
    options = {o for p in cmd.params for o in (*p.opts, *p.secondary_opts)}
    for i, token in enumerate(rest):
        if token == "--":  # `results run -- <dexshare command>`
            if i + 1 < len(rest):
                _check_command(["dexshare", *rest[i + 1 :]], where)
            return
        if token.startswith("--"):
            name = token.split("=")[0]
            assert name in options, f"{where}: `{' '.join(path)}` has no option {name} ({sorted(options)})"


def _commands() -> list[tuple[str, str]]:
    return [(f"{page.relative_to(ROOT)}", line) for page in PAGES for line in _command_lines(page.read_text())]


def test_readme_is_a_short_user_document():
    text = README.read_text()
    assert len(text.splitlines()) <= 300
    assert "make install" in text and "make demo" in text
    assert any("make test" in block for block in _bash_blocks(text)), "the README's test command is `make test`"
    assert "make test" in (ROOT / ".ci" / "run").read_text(), ".ci/run runs the README's test command"
    for heading in ("## Quick start", "## Layers", "## Conventions", "## Read more"):
        assert heading in text


def test_one_page_per_layer_and_the_architecture_page():
    missing = [layer for layer in LAYERS if not (DOCS / f"{layer}.md").is_file()]
    assert not missing, f"docs/ has no page for {missing}"
    assert (DOCS / "architecture.md").is_file() and (DOCS / "results.md").is_file()


def test_architecture_page_gives_a_reason_for_every_module_over_400_lines():
    page = (DOCS / "architecture.md").read_text()
    big = [p for p in sorted((ROOT / "dexshare").rglob("*.py")) if len(p.read_text().splitlines()) > 400]
    missing = [
        str(p.relative_to(ROOT / "dexshare")) for p in big if f"`{p.relative_to(ROOT / 'dexshare')}`" not in page
    ]
    assert not missing, f"docs/architecture.md gives no reason for {missing} (over 400 lines)"


@pytest.mark.parametrize(("where", "line"), _commands(), ids=lambda v: v if "/" in v or v.endswith(".md") else None)
def test_documented_commands_exist(where, line):
    _check_command(shlex.split(line.replace("...", "")), where)


def test_the_check_catches_a_wrong_command():
    with pytest.raises(AssertionError, match="is not a command"):
        _check_command(["dexshare", "bench", "nonexistent"], "here")
    with pytest.raises(AssertionError, match="has no option --nope"):
        _check_command(["dexshare", "results", "run", "--name", "x", "--", "bench", "dataset", "--nope"], "here")


def test_referenced_files_exist():
    """Relative links and repository paths named in the README and docs/ exist."""
    missing = []
    for page in PAGES:
        text = page.read_text()
        for target in re.findall(r"\]\(([^)#]+)\)", text):
            if "://" not in target and not (page.parent / target).exists():
                missing.append(f"{page.name}: {target}")
        for path in re.findall(r"`((?:examples|docs|tests|robots)/[\w./-]+\.(?:py|md|txt|urdf))`", text):
            if not (ROOT / path).exists():
                missing.append(f"{page.name}: {path}")
    assert not missing


def test_readme_custom_rig_example_runs():
    """The README's own-rig example (the first Python block) runs as written."""
    block = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)[0]
    code = block + "\nassert a.shape == (22,) and shared is not None and shared.gamma == 0.3\n"
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
