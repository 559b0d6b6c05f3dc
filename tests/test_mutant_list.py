"""The mutant list (tests/mutate/mutants.toml) stays applicable: every mutant's text occurs once
in its file, so `make mutate` measures what it says rather than stopping at a stale entry.
Inside a mutation workspace one mutant is applied: its file holds the replacement instead, and
that is not a stale entry (else this test would "kill" every mutant)."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_every_mutant_applies():
    doc = tomllib.loads((ROOT / "tests" / "mutate" / "mutants.toml").read_text())
    ms = doc["mutant"]
    assert len(ms) >= 40 and len({(m["file"], m["find"]) for m in ms}) == len(ms)
    stale = []
    for m in ms:
        text = (ROOT / m["file"]).read_text()
        if text.count(m["find"]) != 1 and not (text.count(m["find"]) == 0 and m["replace"] in text):
            stale.append(f"{m['file']}: {m['why']} ({text.count(m['find'])} occurrences)")
        assert m["find"] != m["replace"]
    applied = [m for m in ms if (ROOT / m["file"]).read_text().count(m["find"]) == 0]
    assert stale == [] and len(applied) <= 1, (stale, [m["why"] for m in applied])
