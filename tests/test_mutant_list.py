"""The mutant list (tests/mutate/mutants.toml) stays applicable: every mutant's text occurs once
in its file, so `make mutate` measures what it says rather than stopping at a stale entry."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_every_mutant_applies():
    sys.path.insert(0, str(ROOT / "tests" / "mutate"))
    try:
        import run
    finally:
        sys.path.pop(0)
    ms = run.load()
    assert len(ms) >= 40 and len({(m.file, m.find) for m in ms}) == len(ms)
