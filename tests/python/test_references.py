"""Every reference in the repository resolves inside it (or is a public citation).

Scans the tracked text files for paths of the repository's own folders (``docs/...md``,
``include/dcmpc/...hpp``, ``python/dcmpc/...py``, ...) and checks that each exists, and for
references to documents a user of the repository does not have (developer notes outside the tree,
issue numbers of our tracker).
"""
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TEXT = (".md", ".py", ".cpp", ".hpp", ".h", ".toml", ".sh", ".txt", ".cmake", ".in", ".csv", ".xml")
FOLDERS = ("docs", "include", "src", "python", "tests", "benchmarks", "scripts", "fuzz", "bindings", "examples",
           "cmake", ".ci")
PATH = re.compile(r"(?<![\w./-])((?:%s)/[\w./-]*\w\.(?:md|hpp|cpp|h|py|toml|sh|csv|txt|xml|json|png|gif|mp4|cmake|in))"
                  % "|".join(re.escape(f) for f in FOLDERS))
#: documents outside the repository, and our own tracker's issue numbers
FORBIDDEN = re.compile(r"shared/reference|\.\./shared/|reference notes|\bissues? #?\d+\b", re.IGNORECASE)
#: paths that are produced, not tracked (written by a run)
GENERATED = re.compile(r"^benchmarks/results/.*\.(json|txt)$|^docs/results/|^tests/python/.*\.json$")


#: folders of a working tree that are not the repository's content
SKIP_DIRS = {".git", "build", "out", "results", "__pycache__", ".pytest_cache"}


def _tracked():
    """The repository's text files (git's list when available, else a walk of the tree)."""
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        return [ROOT / p for p in out.splitlines() if p.endswith(TEXT) and (ROOT / p).is_file()]
    except (OSError, subprocess.CalledProcessError):
        return [p for p in ROOT.rglob("*") if p.is_file() and p.name.endswith(TEXT)
                and not any(part in SKIP_DIRS or part.startswith(".venv") for part in p.relative_to(ROOT).parts)]


def test_the_scan_finds_references():
    found = [m for f in _tracked() for m in PATH.findall(f.read_text(encoding="utf-8", errors="replace"))]
    assert len(found) > 50 and "docs/formulation.md" in found


def test_every_repository_path_mentioned_exists():
    missing = []
    for f in _tracked():
        for m in PATH.findall(f.read_text(encoding="utf-8", errors="replace")):
            path = m.rstrip(".")
            if not (ROOT / path).exists() and not GENERATED.match(path):
                missing.append(f"{f.relative_to(ROOT)}: {path}")
    assert not missing, "\n".join(sorted(set(missing)))


def test_no_reference_to_documents_outside_the_repository():
    bad = []
    for f in _tracked():
        for i, line in enumerate(f.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if FORBIDDEN.search(line) and f.name != "test_references.py":
                bad.append(f"{f.relative_to(ROOT)}:{i}: {line.strip()[:120]}")
    assert not bad, "\n".join(bad)
