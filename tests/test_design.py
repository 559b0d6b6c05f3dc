"""Design points: the field table from C, design files and their errors."""

import pytest

from pyharness import design


def test_default_has_every_field_and_validates():
    d = design.default()
    assert set(d) == set(design.fields())
    assert d["out_bits"] == 8 and d["out_round"] in ("trunc", "half_up")
    assert design.resolve() == d


def test_override_round_trips():
    d = design.resolve({"subpixel_bits": 2, "out_round": "trunc", "prestep": False, "clock_mhz": 333.5})
    assert d["subpixel_bits"] == 2 and d["out_round"] == "trunc" and d["prestep"] is False
    assert d["clock_mhz"] == 333.5


@pytest.mark.parametrize(
    "text, words",
    [
        ("subpixel_bit = 3\n", ["unknown design field 'subpixel_bit'"]),
        ("subpixel_bits = 9\n", ["subpixel_bits", "out of range", "[0, 8]"]),
        ("subpixel_bits = 2.5\n", ["subpixel_bits", "integer"]),
        ("subpixel_bits = \"4\"\n", ["subpixel_bits", "integer"]),
        ("out_bits = 9\n", ["out_bits", "8, 10, 12, 16"]),
        ("out_round = \"nearest\"\n", ["out_round", "trunc, half_up"]),
        ("out_round = \"half_even\"\n", ["out_round", "same codes as \"half_up\"", "docs/design.md"]),
        ("prestep = 1\n", ["prestep", "true or false"]),
        ("clock_mhz = nan\n", ["clock_mhz", "finite"]),
        ("width = -5\n", ["width", "out of range"]),
        ("dda_frac_bits = 8\ncolor_frac_bits = 12\n", ["dda_frac_bits", "color_frac_bits"]),
        ("coord_int_bits = 9\nwidth = 1280\n", ["exceed 2^(coord_int_bits-1)"]),
        ("subpixel_bits = [\n", ["TOML syntax error"]),
    ],
)
def test_bad_design_file(tmp_path, text, words):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(design.DesignError) as e:
        design.resolve(design.load_file(p), where=str(p))
    msg = str(e.value)
    assert str(p) in msg
    for w in words:
        assert w in msg, msg


def test_missing_design_file(tmp_path):
    with pytest.raises(design.DesignError, match="not found"):
        design.load_file(tmp_path / "nope.toml")


def test_every_field_is_documented():
    from pathlib import Path

    doc = (Path(__file__).resolve().parent.parent / "docs" / "design.md").read_text()
    for name in design.fields():
        assert f"`{name}`" in doc, f"docs/design.md does not describe design field {name}"


def test_field_table_of_the_docs_matches_the_model():
    # each row of docs/design.md's table: kind, default and meaning as the C field table has them
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parent.parent / "docs" / "design.md").read_text()
    d = design.default()
    for name, f in design.fields().items():
        m = re.search(r"^\| `%s` \| (\w+) \| ([^|]+) \| ([^|]+) \| ([^|]+) \|$" % name, doc, re.M)
        assert m, f"docs/design.md has no table row for {name}"
        kind, allowed, default, meaning = (x.strip() for x in m.groups())
        if f.kind == "enum":
            # the values the docs allow are the model's choices, no more and no fewer
            assert allowed == ", ".join(f.choices), (name, allowed, f.choices)
        v = d[name]
        shown = ("true" if v else "false") if isinstance(v, bool) else (f'"{v}"' if f.kind == "auto" and v == "auto"
                                                                      else str(v))
        assert (kind, meaning) == (f.kind, f.doc), name
        assert default.strip('"') == shown.strip('"'), (name, default, shown)


def test_the_kept_conversions_are_the_conversions_made_afresh():
    """to_struct and from_struct keep what they made: the same bytes and dicts as made afresh,
    each caller its own copy, and a value of another type still refused where the kept one
    was valid (True and 1, 20 and 20.0 are one key to a dict)."""
    from pyharness.corpus import RngDraw, draw_design

    for seed in range(20):
        d = draw_design(RngDraw(seed), 64, 48)
        a, b = design.to_struct(d), design.to_struct(d)
        assert bytes(a) == bytes(b) == bytes(design._to_struct(d, "design")) and a is not b
        x = design.from_struct(a)
        assert x == design._from_struct(a) == d
        x["dda_frac_bits"] = -1
        assert design.from_struct(a) == d
    design.to_struct({"prestep": True, "dda_frac_bits": 20})
    with pytest.raises(design.DesignError, match="here: prestep = 1; expected true or false"):
        design.to_struct({"prestep": 1, "dda_frac_bits": 20}, "here")
    with pytest.raises(design.DesignError, match="dda_frac_bits = 20.0; expected an integer"):
        design.to_struct({"prestep": True, "dda_frac_bits": 20.0})
