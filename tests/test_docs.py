"""The documents name files that exist: every repository path written in backticks in the README
and docs/*.md (``crates/...``, ``examples/x.toml``, ``mass/kinds/ring.rs``, ``plots/report.py``)
resolves against the repository root or one of the source roots a document writes relative to."""

from __future__ import annotations

import itertools
import re
from pathlib import Path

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
