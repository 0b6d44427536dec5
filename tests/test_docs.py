"""The documents name files that exist: every repository path written in backticks in the README
and docs/*.md (``crates/...``, ``examples/x.toml``, ``mass/kinds/ring.rs``, ``plots/report.py``)
resolves against the repository root or one of the source roots a document writes relative to."""

from __future__ import annotations

import itertools
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
#: Where a document's relative paths may start.
BASES = [
    ROOT,
    ROOT / "crates" / "deploydyn-core",
    ROOT / "crates" / "deploydyn-core" / "src",
    ROOT / "python" / "deploydyn",
    ROOT / "tests",
    ROOT / "examples",
    ROOT / "benchmarks",
]
EXT = (".py", ".rs", ".toml", ".csv", ".md", ".sh", ".png", ".json", ".js", ".html", ".pyi")
#: Files a run, a sweep or a design writes (named in the docs, not in the repository).
WRITTEN = re.compile(
    r"^(out|DIR|OUT|tmp|/tmp|~|\.venv|pareto)/|/(report\.html|summary\.json|best\.toml|design\.json)$"
)


def _expand(token: str) -> list[str]:
    """``a/{b,c}.rs`` -> ``a/b.rs``, ``a/c.rs``."""
    parts = re.split(r"\{([^}]*)\}", token)
    choices = [[p] if i % 2 == 0 else p.split(",") for i, p in enumerate(parts)]
    return ["".join(c) for c in itertools.product(*choices)]


def named_paths(text: str) -> list[str]:
    out = []
    for token in re.findall(r"`([^`\s]+)`", text):
        token = token.split(":")[0].rstrip(".,;)")
        if "/" not in token or not token.endswith(EXT) or WRITTEN.search(token) or "<" in token or "*" in token:
            continue
        if token.startswith(("http", "deploydyn.", "../")):
            continue
        out.extend(_expand(token))
    return out


def test_every_file_a_document_names_exists() -> None:
    missing = []
    n = 0
    for doc in DOCS:
        for path in named_paths(doc.read_text(encoding="utf-8")):
            n += 1
            if not any((base / path).exists() for base in BASES):
                missing.append(f"{doc.relative_to(ROOT)}: {path}")
    assert n > 30, f"the parser found only {n} paths"
    assert not missing, "\n".join(missing)


def test_the_path_finder_finds_a_missing_file() -> None:
    paths = named_paths("see `examples/not_shipped.toml` and `mass/kinds/{ring,boom}.rs`, `out/x/report.html`")
    assert paths == ["examples/not_shipped.toml", "mass/kinds/ring.rs", "mass/kinds/boom.rs"]
    assert not any((b / paths[0]).exists() for b in BASES)


def test_the_files_an_example_in_a_document_reads_are_shipped() -> None:
    """A scenario, sweep or design shown in a document that names a base scenario or a table
    (``base = "x.toml"``, ``file = "x.csv"``) names one that the repository ships (examples/)."""
    missing = []
    for doc in DOCS:
        text = doc.read_text(encoding="utf-8")
        for name in re.findall(r'^\s*(?:base|file)\s*=\s*"([^"]+\.(?:toml|csv))"', text, flags=re.M):
            if not any((base / name).exists() for base in BASES):
                missing.append(f"{doc.relative_to(ROOT)}: {name}")
    assert not missing, "\n".join(missing)


# ---------------------------------------------------------------------------------------------
# Every command block of the README and the tutorial runs (issue 20, section 5)
# ---------------------------------------------------------------------------------------------
#: The documents whose ```sh / ```bash / ```console blocks are run.
COMMAND_DOCS = ("README.md", "docs/tutorial.md")
FENCE = re.compile(r"^```(sh|bash|console)[ \t]*\n(.*?)^```", re.M | re.S)


class Skip:
    """A block not run, and why."""

    def __init__(self, reason: str) -> None:
        self.reason = reason


class Run:
    """A block run command by command in a fresh directory holding a copy of examples/.
    ``edits`` (file -> [(old, new)]) shorten the copied files of a command that has no
    ``--set`` and would take minutes (sweeps, designs: fewer runs, same keys); every documented
    ``deploydyn run`` takes less than ~30 s, so none is shortened with ``--set``. ``exit`` is the
    exit code the document gives."""

    def __init__(self, *, edits: dict[str, list[tuple[str, str]]] | None = None, exit: int = 0) -> None:
        self.edits = edits or {}
        self.exit = exit


#: Every command block, by document and its first line (a block missing here fails the test; an
#: entry without a block too). Measured on 2 shared cores: each `deploydyn run` 3-7 s of CPU (figures
#: and report included), the shortened design 12 s, the shortened sweep block 6 s.
BLOCKS: dict[tuple[str, str], Skip | Run] = {
    ("README.md", "make demo   # creates .venv, builds the package (release), runs the paper scenario into out/paper/"):
        Skip("builds .venv and the release package with cargo, and `make test` runs the whole suite"),
    ("README.md", "pip install .                     # from a clone (needs Rust >= 1.87 and a C compiler): engine, API, CLI"):
        Skip("installs the package and builds a wheel with cargo"),
    ("README.md", "deploydyn design examples/design_sequence.toml --out out/design_sequence   # [--dask-local N | --scheduler ADDR]"):
        Run(edits={"examples/design_sequence.toml": [("budget = 1200", "budget = 20")]}),  # 1200 runs of 900 s
    ("README.md", "deploydyn sweep examples/sweep.toml --out out/sweep                  # all cores (1000 paper runs, RK4 h = 1 ms: about a minute)"):
        Run(edits={"examples/sweep.toml": [("n = 1000 ", "n = 12 ")]}),  # 1000 paper runs
    ("docs/tutorial.md", "deploydyn config paper > my.toml      # a file to edit"): Run(),
    ("docs/tutorial.md", "deploydyn run --out out/ring10 --set antenna.ring_radius_m=10.0"): Run(),
    ("docs/tutorial.md", "deploydyn run --out out/dur120 --set deployment.duration_s=120.0 --set deployment.ramp_s=20.0"): Run(),
    ("docs/tutorial.md", "deploydyn run --out out/tumble --set 'initial.rate_rel_orbital_rad_s=[0.01, 0.0, 0.005]'"): Run(),
    ("docs/tutorial.md", "deploydyn run --out out/orbit --set orbit.raan_deg=120.0 --set orbit.inclination_deg=97.8 \\"): Run(),
    ("docs/tutorial.md", "$ deploydyn run --out out/steps --set simulation.t_end_s=1.0 --set simulation.output_step_s=0.3"): Run(exit=2),
}  # fmt: skip


def command_blocks(text: str) -> list[tuple[str, str]]:
    """(language, body) of every ```sh, ```bash and ```console block of a Markdown text."""
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(text)]


def commands_of(lang: str, body: str) -> list[tuple[str, list[str]]]:
    """The commands of a block (continuation lines joined) and, in a console block, the output
    lines the document shows after each ``$`` command."""
    out: list[tuple[str, list[str]]] = []
    lines = body.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        i += 1
        if lang == "console":
            if not line.startswith("$ "):
                if out and line.strip():
                    out[-1][1].append(line)
                continue
            line = line[2:]
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        while line.rstrip().endswith("\\") and i < len(lines):
            line = line.rstrip()[:-1] + " " + lines[i].strip()
            i += 1
        out.append((line, []))
    return out


def _all_blocks() -> list[tuple[str, str, str]]:
    found = []
    for doc in COMMAND_DOCS:
        for lang, body in command_blocks((ROOT / doc).read_text(encoding="utf-8")):
            found.append((doc, lang, body))
    return found


def _key(doc: str, body: str) -> tuple[str, str]:
    return doc, body.splitlines()[0].rstrip()


def test_every_command_block_is_run_or_skipped_with_a_reason() -> None:
    blocks = {_key(doc, body) for doc, _, body in _all_blocks()}
    assert len(blocks) >= 10
    assert not blocks - set(BLOCKS), f"blocks neither run nor skipped: {sorted(blocks - set(BLOCKS))}"
    assert not set(BLOCKS) - blocks, f"entries without a block (a document changed): {sorted(set(BLOCKS) - blocks)}"


def test_the_block_parser_joins_continuations_and_reads_console_output() -> None:
    body = "deploydyn run --out a \\\n    --set x=1   # note\n# a comment\n\nmake demo\n"
    assert commands_of("sh", body) == [("deploydyn run --out a  --set x=1   # note", []), ("make demo", [])]
    assert commands_of("console", "$ deploydyn run\nerror: x\n\n$ ls\n") == [("deploydyn run", ["error: x"]), ("ls", [])]
    text = "a\n```sh\nls\n```\n```toml\nx = 1\n```\n```console\n$ pwd\n```\n"
    assert command_blocks(text) == [("sh", "ls\n"), ("console", "$ pwd\n")]


def _shell(command: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run one documented command with bash, ``deploydyn`` being this Python's ``-m deploydyn``."""
    script = f'deploydyn() {{ "{sys.executable}" -m deploydyn "$@"; }}\n{command}\n'
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(["bash", "-c", script], cwd=cwd, env=env, capture_output=True, text=True, timeout=900,
                          stdin=subprocess.DEVNULL)  # fmt: skip


@pytest.mark.parametrize("block", [_key(d, b) for d, _, b in _all_blocks()], ids=lambda k: f"{k[0]}:{k[1][:40]}")
def test_a_documented_command_block_runs(block: tuple[str, str], tmp_path: Path) -> None:
    how = BLOCKS.get(block)
    if how is None:
        pytest.fail(f"{block}: neither run nor skipped (add it to BLOCKS)")
    if isinstance(how, Skip):
        pytest.skip(how.reason)
    doc, lang, body = next((d, lg, b) for d, lg, b in _all_blocks() if _key(d, b) == block)
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    (tmp_path / "docs").mkdir()  # as in a clone: the README regenerates its figures there
    for name, edits in how.edits.items():
        p = tmp_path / name
        text = p.read_text(encoding="utf-8")
        for old, new in edits:
            assert text.count(old) == 1, f"{name}: {old!r} (the shortening no longer applies)"
            text = text.replace(old, new)
        p.write_text(text, encoding="utf-8")
    commands = commands_of(lang, body)
    assert commands
    for command, shown in commands:
        proc = _shell(command, tmp_path)
        assert proc.returncode == how.exit, f"{doc}: {command}\nexit {proc.returncode}\n{proc.stderr[-2000:]}"
        for line in shown:  # what the document says the command prints
            assert line in proc.stdout + proc.stderr, f"{doc}: {command}: does not print {line!r}:\n{proc.stderr}"
    if how.exit != 0:  # a refused command writes nothing
        assert not (tmp_path / "out").exists(), sorted(p.name for p in (tmp_path / "out").iterdir())


# ---------------------------------------------------------------------------------------------
# No file cites the audit-time notes that are not in the repository (issue 20, section 5)
# ---------------------------------------------------------------------------------------------
#: The name of the notes (spelled in two parts so that this file does not cite them itself).
NOTES = "MODEL" + "-NOTES"
#: Directories not searched: version control, build and tool caches, environments, run outputs.
NOT_SEARCHED = {".git", "target", ".venv", "__pycache__", ".mypy_cache", ".pytest_cache", ".hypothesis",
                "node_modules", "out", ".peers-venv"}  # fmt: skip
#: Files allowed to cite the notes: none (the crates' citations now name docs/model.md sections).
CRATES_TODO: set[str] = set()


def files_citing(root: Path, needle: str) -> list[str]:
    """Repository-relative paths of the text files under ``root`` that contain ``needle``."""
    out = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames if d not in NOT_SEARCHED]
        for name in filenames:
            p = Path(dirpath) / name
            try:
                if p.stat().st_size > 20_000_000 or not p.is_file():
                    continue
                data = p.read_bytes()
            except OSError:
                continue
            if b"\0" in data[:4096]:  # binary (the compiled extension, images)
                continue
            if needle.encode() in data:
                out.append(p.relative_to(root).as_posix())
    return sorted(out)


def test_no_file_cites_notes_that_are_not_in_the_repository() -> None:
    """The model notes of the audit are not shipped: code and documents cite docs/model.md."""
    citing = set(files_citing(ROOT, NOTES))
    assert not citing - CRATES_TODO, f"cite docs/model.md instead of {NOTES}: {sorted(citing - CRATES_TODO)}"


def test_the_citation_search_finds_a_citation(tmp_path: Path) -> None:
    (tmp_path / "a.py").write_text(f"# see {NOTES}, eq. 8\n")
    (tmp_path / "b.so").write_bytes(b"\0\0" + NOTES.encode())
    (tmp_path / "target").mkdir()
    (tmp_path / "target" / "c.rs").write_text(NOTES)
    assert files_citing(tmp_path, NOTES) == ["a.py"]
