"""The user guide: README.md's commands run as written, its links resolve, it stays a guide."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from conftest import REPO, copy_workflow, snakemake

README = REPO / "README.md"
#: The pages a reader is sent to: the README, docs/ and config/README.md.
PAGES = [README, REPO / "config" / "README.md", *sorted((REPO / "docs").glob("*.md"))]
#: The README's length limit (lines).
MAX_LINES = 200


def bash_blocks(text: str) -> list[str]:
    """The lines of every ```bash block, comments and continuations joined."""
    lines = []
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            command = line.split("  #")[0].split(" # ")[0].strip()
            if command:
                lines.append(command)
    return lines


def snakemake_commands(text: str) -> list[list[str]]:
    """Each ``snakemake`` command of the README's bash blocks, as its arguments after the program,
    the ``&&``-joined parts of a line taken apart."""
    commands = []
    for line in bash_blocks(text):
        for part in line.split("&&"):
            words = shlex.split(part)
            if words and Path(words[0]).name == "snakemake":
                commands.append(words[1:])
    return commands


def test_the_readme_is_a_short_guide_without_commit_hashes_or_tuning_rounds():
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= MAX_LINES
    assert not re.findall(r"`[0-9a-f]{7,40}`", text), "a commit hash"
    assert not re.search(r"\bround \d|\brounds \d|tune\d+\.yaml|round\d", text, re.I), "a tuning round"
    # The quick study is among the first commands a reader meets.
    assert "--configfile config/quick.yaml" in bash_blocks(text)[1]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_resolves(page):
    text = page.read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)\s]+)\)", text)
    assert targets or page != README
    for target in targets:
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue
        path = (page.parent / target.split("#")[0]).resolve()
        assert path.exists(), f"{page.relative_to(REPO)}: {target} does not exist"


def test_every_snakemake_command_of_the_readme_dry_runs_and_plans_the_jobs_it_states(tmp_path):
    """Each command runs as written from a fresh clone (a dry run; the SLURM profile's is run for
    real by tests/test_slurm.py); the timing table's job counts are those the dry runs plan."""
    text = README.read_text(encoding="utf-8")
    commands = snakemake_commands(text)
    assert len(commands) >= 4
    workdir = copy_workflow(tmp_path)
    planned = {}
    for args in commands:
        assert "--profile" not in args
        done = snakemake(workdir, *args, "-n", timeout=300)
        assert done.returncode == 0, f"snakemake {' '.join(args)}:\n{done.stderr[-3000:]}"
        total = re.search(r"^total\s+(\d+)", done.stdout + done.stderr, re.M)
        planned[tuple(args)] = int(total.group(1))
    stated = dict(re.findall(r"^\| (quick study|default study) \| (\d+) \|", text, re.M))
    assert int(stated["quick study"]) == planned[("--cores", "2", "--configfile", "config/quick.yaml")]
    assert int(stated["default study"]) == planned[("--cores", "2")]
