"""spanfx command line.

Examples:
  spanfx render teapot --out out/teapot
  spanfx render my_scene.toml --design narrow.toml --width 640 --height 360
  spanfx scenes
  spanfx normtable --out out/normtable
  spanfx persptable --out out/persptable
  spanfx design > my_design.toml
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

from . import design as design_mod
from .mesh import MeshError
from .native import SpanfxError
from .scene import SceneError, builtin_scenes, load_scene
from .synth import SynthError


class UsageError(ValueError):
    """A command-line value out of range; the message names the option."""


MAX_THREADS = 64  # SPANFX_MAX_THREADS, rtl_model/engine.h


def check_options(args, out: str | Path | None = None) -> None:
    """Checks --width, --height, --seed and the output directory before any work is done."""
    f = design_mod.fields()
    for opt in ("width", "height"):
        v = getattr(args, opt, None)
        if v is not None and not (f[opt].min <= v <= f[opt].max):
            raise UsageError(f"--{opt} {v}: expected an integer from {f[opt].min:g} to {f[opt].max:g} "
                             f"(frame {opt} in pixels)")
    threads = getattr(args, "threads", None)
    if threads is not None and not (1 <= threads <= MAX_THREADS):
        raise UsageError(f"--threads {threads}: expected an integer from 1 to {MAX_THREADS} (the model's threads; "
                         f"the frame is the same on any number)")
    seed = getattr(args, "seed", None)
    if seed is not None and not (0 <= seed < 2**64):
        raise UsageError(f"--seed {seed}: expected an integer from 0 to {2**64 - 1}")
    out = out if out is not None else getattr(args, "out", None)
    if out and Path(out).exists() and not Path(out).is_dir():
        raise UsageError(f"--out {out}: exists and is not a directory (nothing was written)")


def _design_file(args) -> dict:
    """The --design file's fields; a file that sets the frame size is warned about: the frame
    belongs to the scene and the command line (--width, --height), which override it."""
    if not getattr(args, "design", None):
        return {}
    d = design_mod.load_file(args.design)
    sizes = {k: d[k] for k in ("width", "height") if k in d}
    if sizes:
        cli_set = [k for k in sizes if getattr(args, k, None) is not None]
        told = ", ".join(f"{k} = {v}" for k, v in sizes.items())
        print(f"spanfx: warning: {args.design} sets {told}, overriding the scene's frame size"
              + (f" (--{' and --'.join(cli_set)} override{'s' if len(cli_set) == 1 else ''} it in turn)" if cli_set else "")
              + "; the frame belongs to the scene and --width/--height: `spanfx design` leaves them out",
              file=sys.stderr)
    return d


def _progress(msg: str) -> None:
    print(f"  .. {msg}", file=sys.stderr, flush=True)


def _table(rows: list[tuple[str, str]]) -> str:
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{w}}  {v}" for k, v in rows)


def chip_line(m: dict) -> str:
    """The chip the scene needs, in a line: positions, colour channels, the units left out."""
    dp = m["datapaths"]
    depth = dp["depth"]
    parts = [f"sQ{dp['position_bits']['bits']}.{m['design']['subpixel_bits']} positions",
             f"{dp['color_channels']['channels']} colour channel{'s' if dp['color_channels']['channels'] > 1 else ''}",
             "depth unit" + (" (primitives overlap)" if depth["overlap"] else "") if depth["present"]
             else "no depth unit"]
    left = [u for u in m["units_omitted"] if u != "depth"]
    if left:
        parts.append("without " + ", ".join(left))
    return "; ".join(parts)


def silent_line(m: dict) -> str:
    """The no-silent-error check in a line: pixels above the design's bound with no event of their
    primitive to explain them (pyharness/bounds.py), and what the bound left out."""
    b = m["bound"]
    extra = []
    if b["excused_pixels"]:
        extra.append(f"{b['excused_pixels']:,} pixels of {b['excused_primitives']} primitives with events left out")
    if b["gate_pixels"]:
        extra.append(f"{b['gate_pixels']:,} at the N.L = 0 gate")
    if b["pixels_unbounded"]:
        extra.append(f"{b['pixels_unbounded']:,} without a bound")
    head = f"{m['silent_error_pixels']}" + (" (SILENT ERROR: above the bound, no event explains it)"
                                            if m["silent_error_pixels"] else "")
    return head + (f"; bound max {b['max_lsb']:g} LSB" if b["max_lsb"] is not None else "") + (
        "; " + ", ".join(extra) if extra else "")


def summary_rows(m: dict) -> list[tuple[str, str]]:
    psnr = "inf (bit-exact)" if m["psnr_db"] is None else f"{m['psnr_db']:.2f} dB"
    sat = sum(m["saturation_events"].values())
    wrap = sum(m["wrap_events"].values())
    return [
        ("scene", f"{m['scene']['name']} ({m['scene']['width']}x{m['scene']['height']}, {m['scene']['primitives']} primitives)"),
        ("pixels shaded", f"{m['pixels_shaded']:,}"),
        ("max |error|", f"{m['max_abs_lsb']} LSB" + (
            f" (shading; visibility errors apart: {m['primitive_mismatch_pixels']:,} pixels up to "
            f"{m['visibility_max_abs_lsb']} LSB)" if m.get("primitive_mismatch_pixels") and m["cycles_by_unit"]["depth"]
            else "")),
        ("mean / rms |error|", f"{m['mean_abs_lsb']:.4f} / {m['rms_lsb']:.4f} LSB"),
        ("exact / within 1 LSB", f"{100 * m['exact_fraction']:.3f} % / {100 * m['within_1lsb_fraction']:.3f} %"),
        ("PSNR vs exact", psnr),
        *([("FLIP", f"mean {m['flip_mean']:.5f}, max {m['flip_max']:.3f}")] if "flip_mean" in m else []),
        ("coverage mismatch", f"{m['coverage_mismatch_pixels']} pixels"),
        *([("visibility errors (z-buffer precision)" if m["cycles_by_unit"]["depth"] else "primitive mismatch",
            f"{m['primitive_mismatch_pixels']} pixels, max {m['visibility_max_abs_lsb']} LSB")]
          if m.get("primitive_mismatch_pixels") else []),
        *([("chip", chip_line(m))] if "datapaths" in m else []),
        *([("auto fields", ", ".join(f"{k} = {m['design_resolved'][k]}" for k in m["design_auto_fields"]))]
          if m.get("design_auto_fields") else []),
        *([("Gouraud vs Phong reference", f"max {m['gouraud_vs_phong_reference']['max_abs_lsb']} LSB, "
                                          f"rms {m['gouraud_vs_phong_reference']['rms_lsb']:.3f} LSB")]
          if "gouraud_vs_phong_reference" in m else []),
        *([("Affine vs perspective reference", f"max {m['affine_vs_perspective']['max_abs_lsb']} LSB, "
                                               f"rms {m['affine_vs_perspective']['rms_lsb']:.3f} LSB")]
          if "affine_vs_perspective" in m else []),
        ("saturation / wrap events", f"{sat} / {wrap}"),
        *([("silent error pixels", silent_line(m))] if "silent_error_pixels" in m else []),
        ("cycles", f"{m['cycles_total']:,}"),
        ("frame time", f"{m['frame_time_ms']:.3f} ms at {m['clock_mhz']:g} MHz"),
        ("model / reference time", f"{m['sim_seconds']['model']:.3f} s / {m['sim_seconds']['reference']:.3f} s"),
    ]


def cmd_render(args) -> int:
    from .outset import check_target
    from .render import RENDER_FILES, render, write_outputs

    check_options(args)
    overrides = _design_file(args)
    scene = load_scene(args.scene)
    out = Path(args.out or f"out/{scene.name}")
    check_options(args, out)
    check_target(out, "render", RENDER_FILES)
    t0 = time.perf_counter()
    frame = render(scene, overrides, args.width, args.height, progress=_progress, threads=args.threads)
    _progress(f"writing {out}/")
    m = write_outputs(frame, out)
    written = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    print(f"spanfx render: wrote {', '.join(written)} to {out}/ in {time.perf_counter() - t0:.2f} s")
    print(_table(summary_rows(m)))
    if m.get("worst_pixels") and m["max_abs_lsb"] > 0:
        print("  worst pixels (x, y: primitive, channel: model code / reference, error, the design's bound there):")
        for w in m["worst_pixels"]:
            extra = ("; events: " + ", ".join(w["events"])) if w["events"] else ""
            other = "" if w["same_primitive"] else "; the reference drew another primitive here"
            bound = "no bound" if w["bound_lsb"] is None else f"bound {w['bound_lsb']:g}"
            print(f"    ({w['x']}, {w['y']}): primitive {w['primitive']} ({w['shading']}), {w['channel']}: "
                  f"{w['model_code']} / {w['reference']:.3f}, {w['error_lsb']} LSB, {bound}{extra}{other}")
        sat = {u: v for u, v in m["saturation_events"].items() if v}
        print("  which unit: `spanfx budget " + args.scene + "` ranks the stages by the error each adds"
              + (f"; saturating here: {', '.join(f'{u} ({v:,})' for u, v in sat.items())}" if sat else ""))
    for e in m.get("silent_errors", []):
        print(f"  silent: pixel ({e['x']}, {e['y']}) primitive {e['primitive']} channel {e['channel']}: model "
              f"{e['model_code']}, reference {e['reference']:.6f} ({e['error_lsb']} LSB, bound {e['bound_lsb']:g})")
    return 0


def cmd_scenes(args) -> int:
    rows = builtin_scenes()
    w = max(len(n) for n, _ in rows)
    for name, desc in rows:
        print(f"{name:<{w}}  {desc}")
    return 0


def cmd_persptable(args) -> int:
    from . import persptable
    from .outset import check_target

    check_options(args)
    out = check_target(args.out, "persptable", persptable.FILES)
    _progress(f"{len(persptable.configurations())} interpolation variants x {len(persptable.RATIOS)} depth ratios x "
              f"{len(persptable.SPANS)} span lengths")
    rows = persptable.write(out)
    print(f"spanfx persptable: wrote persptable.csv ({len(rows)} rows), persptable.md, persptable.png to {out}/")
    print(persptable.summary_markdown(rows))
    return 0


def cmd_normtable(args) -> int:
    from . import normtable

    from .outset import check_target

    check_options(args)
    out = check_target(args.out, "normtable", normtable.FILES)
    _progress(f"{len(normtable.configurations())} normaliser variants x {len(normtable.ANGLES)} angles")
    rows = normtable.write(out)
    print(f"spanfx normtable: wrote normtable.csv ({len(rows)} rows), normtable.md, normtable.png to {out}/")
    print(normtable.summary_markdown(rows))
    return 0


def cmd_vectors(args) -> int:
    from . import vectors

    if args.golden:
        _progress(f"golden set from {vectors.GOLDEN_LIST}")
        names = vectors.write_golden(Path(args.out) if args.out else vectors.GOLDEN_DIR)
        print(f"spanfx vectors: wrote {len(names)} golden sets: {', '.join(names)}")
        return 0
    if not args.scene or not args.out:
        raise ValueError("vectors: give SCENE and --out DIR (or --golden)")
    check_options(args)
    overrides = _design_file(args)
    load_scene(args.scene)  # a bad scene is named before the output directory is looked at
    vectors.check_out(args.out)
    m = vectors.write(args.scene, overrides, args.out, args.width, args.height, args.seed, args.level)
    rows = [(name, f"{f['records']:,} records x {f['record_bits']} bits") for name, f in m["files"].items()]
    print(f"spanfx vectors: wrote {len(rows)} files and manifest.json to {args.out}/")
    print(_table(rows))
    return 0


def cmd_stability(args) -> int:
    import tempfile

    from . import stability

    from .outset import check_target

    check_options(args)
    designs = [("default", {})] + [(Path(f).stem, design_mod.load_file(f)) for f in args.design or []]
    out = check_target(args.out, "stability", stability.FILES)
    with tempfile.TemporaryDirectory() as tmp:
        rows = stability.run(designs, Path(tmp), progress=_progress)
    stability.write(rows, out)
    counts = {v: sum(r["verdict"] == v for r in rows) for v in ("within bound", "flagged", "fails")}
    print(f"spanfx stability: {len(rows)} runs ({len(stability.CASES)} cases x {len(designs)} designs) -> "
          f"{out}/stability.md, stability.json")
    shown = lambda v: "-" if v is None else f"{v:g}"
    print(_table([(f"{r['case']} [{r['design']}]", f"{r['verdict']}: max {r.get('max_abs_lsb', '-')} LSB, "
                   f"design's bound {shown(r.get('bound_lsb'))}") for r in rows]))
    print(_table([(k, str(v)) for k, v in counts.items()]))
    return 0


def cmd_budget(args) -> int:
    from . import budget

    from .outset import check_target

    check_options(args)
    scenes = list(args.scene)
    check_target(args.out, "budget", budget.FILES if len(scenes) == 1 else budget.SUITE_FILES)
    overrides = _design_file(args)
    if args.budget:
        budget.parse_budget(args.budget)  # refuse a bad budget before any work
    for sc in scenes:
        load_scene(sc)
    out = Path(args.out)
    if len(scenes) > 1:
        reports, pics = [], []
        for sc in scenes:
            _progress(f"budget: {sc}")
            rep, pic = budget.build(sc, overrides, args.budget, args.width, args.height, progress=_progress,
                                    area_source=args.area_source)
            reports.append(rep)
            pics.append(pic)
        srows = budget.write_suite(reports, pics, args.budget, out)
        print(f"spanfx budget: wrote suite.md, suite.json and a report per scene ({', '.join(scenes)}) to {out}/")
        print(_table([(r["scene"], f"max {r['max_abs_lsb']} LSB, rms {r['rms_lsb']:.4f}, stage adding most: "
                                   f"{r['top_stage']}" + ("" if not args.budget else
                                                         ("; meets the budget" if not r["breaks"] else
                                                          "; breaks " + "; ".join(r["breaks"]))))
                      for r in srows]))
        return 0
    report, pics = budget.build(scenes[0], overrides, args.budget, args.width, args.height, progress=_progress,
                                area_source=args.area_source)
    budget.write(report, pics, out)
    bound = lambda b: "no bound" if b is None else f"{b:g}"
    rows = [(f"{a['rank']}. {a['stage']}", f"alone: max {a['only_this_stage_approximate']['max_abs_lsb']} LSB, "
             f"rms {a['only_this_stage_approximate']['rms_lsb']:.4f}; bound {bound(a['bound_lsb'])}"
             + ("  ABOVE BOUND" if a["above_bound"] else "")) for a in report["attribution"]]
    print(f"spanfx budget: wrote report.html, report.md, report.json to {out}/")
    print(_table(rows))
    if "budget" in report:
        b = report["budget"]
        print(f"  budget {b['budget']}: design " + ("meets it" if not b["design_breaks"] else
                                                    "breaks " + "; ".join(b["design_breaks"])))
        for st in b["stages"]:
            if st["breaks"]:
                fix = st["fix"]["change"] if st["fix"] else "no candidate meets it"
                print(f"    {st['stage']}: breaks; cheapest fix: {fix}")
    return 0


def cmd_sweep(args) -> int:
    import os

    from . import sweep

    check_options(args)
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: expected a positive integer")
    if args.max_points is not None and args.max_points < 1:
        raise UsageError(f"--max-points {args.max_points}: expected a positive integer")
    space = sweep.load_space(args.space)
    out = Path(args.out)
    scheduler = args.scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")
    sweep.check_size(space, args.max_points or sweep.MAX_POINTS)  # before the lock creates --out
    sweep.points(space)  # a constraint that cannot be evaluated is named before any work
    with sweep.SweepLock(out):
        counts = sweep.run(space, out, scheduler=scheduler, workers=args.workers,
                           max_points=args.max_points or sweep.MAX_POINTS, restart=args.restart)
        sweep.summarise(space, out, args.error)
    print(f"spanfx sweep: {counts['points']} design points x {len(space.scenes)} scenes "
          f"({counts['dropped_by_constraints']} dropped by constraints) -> {out}/results.csv, results.parquet, "
          f"pareto.csv, pareto_error_vs_cycles.png, pareto_error_vs_area.png, summary.md")
    print(_table([("rows run now", str(counts["rows_run"])), ("rows already done", str(counts["rows_skipped"])),
                  ("rows failed now", str(counts["rows_failed_now"])),
                  ("where", scheduler or f"{args.workers or os.cpu_count()} local worker processes")]
                 + ([("rows per minute", f"{counts['rows_per_minute']:,.0f}"),
                     ("a row's time (ms)", ", ".join(f"{k} {v * 1e3:.1f}" for k, v in counts["row_seconds"].items()))]
                    if counts["rows_per_minute"] else [])))
    return 0


def cmd_fit(args) -> int:
    from tqdm import tqdm

    from . import budget as budget_mod
    from . import sweep
    from .inputs import TOML_MAX_BYTES, parse_toml, read_regular
    from .outset import check_file_target

    check_options(args, out="")
    budget_mod.parse_budget(args.budget)
    scenes, validate = list(args.scene), list(args.validate or [])
    if args.suite:
        doc, _ = parse_toml(read_regular(args.suite, "suite file", TOML_MAX_BYTES), args.suite)
        unknown = set(doc) - {"fit", "validate"}
        if unknown or not isinstance(doc.get("fit", []), list) or not isinstance(doc.get("validate", []), list):
            raise UsageError(f"{args.suite}: a suite file has fit = [scenes] and validate = [scenes]"
                             + (f"; unknown key(s) {', '.join(sorted(unknown))}" if unknown else ""))
        base = Path(args.suite).parent
        ref = lambda s: str(base / s) if s.endswith(".toml") else s
        scenes += [ref(s) for s in doc.get("fit", [])]
        validate += [ref(s) for s in doc.get("validate", [])]
    if not scenes:
        raise UsageError("fit: give SCENE... or --suite FILE with fit = [...]")
    for sc in scenes + validate:
        load_scene(sc)
    out = check_file_target(args.out or f"out/fit/{Path(scenes[0]).stem}.toml", "fit", sweep.FIT_MARKER)
    space = sweep.load_space(args.space) if args.space else None
    with tqdm(desc="fit: renders", unit="design", file=sys.stderr, dynamic_ncols=True,
              disable=not sys.stderr.isatty() and not os.environ.get("SPANFX_PROGRESS")) as bar:
        r = sweep.fit(scenes, args.budget, args.minimise, space, args.width, args.height, progress=None,
                      validate=validate, bar=bar)
    m = r["metrics"]
    names = ", ".join(Path(s).stem for s in scenes)
    about = {"fitted on": names, "validated on": ", ".join(Path(s).stem for s in validate) or "-",
             "budget": args.budget, "minimise": args.minimise, "method": r["method"],
             "worst over the fit scenes": f"max {m['max_abs_lsb']} LSB, exact {100 * m['exact_fraction']:.3f} %, "
                                          f"{m['area_ge']:,.0f} GE, {m['cycles_total']:,} cycles",
             "renders": r["evaluations"]}
    for v in r["validation"]:
        about[f"validation {v['scene']}"] = (f"max {v['max_abs_lsb']} LSB, exact {100 * v['exact_fraction']:.3f} %"
                                             + (f": breaks {'; '.join(v['breaks'])}" if v["breaks"] else ": meets it"))
    try:
        sweep.write_design_file(r["design"], out, about)
    except OSError as e:
        # the search is done: keep its result where it can be written, and say where
        keep = Path(tempfile.gettempdir()) / f"spanfx-fit-{os.getpid()}.toml"
        sweep.write_design_file(r["design"], keep, about)
        raise OSError(f"--out {out}: {e.strerror or e}; the design found is in {keep}") from e
    print(f"spanfx fit: cheapest design for {args.budget!r} on {names} (minimising {args.minimise}), "
          f"{r['evaluations']} renders -> {out}")
    print(_table([(k, str(v)) for k, v in r["design"].items()]
                 + [("method", r["method"]), ("max |error| (worst scene)", f"{m['max_abs_lsb']} LSB"),
                    ("exact (worst scene)", f"{100 * m['exact_fraction']:.3f} %"),
                    ("area", f"{m['area_ge']:,.0f} GE"), ("cycles (sum)", f"{m['cycles_total']:,}")]))
    if len(r["methods_tried"]) > 1:
        print("  methods tried:")
        for t in r["methods_tried"]:
            print(f"    {t['method']:<20} " + (f"holds, {args.minimise} {t['area_ge' if args.minimise == 'area' else 'cycles_total']:,.0f}"
                                              if t["holds"] else "breaks the budget at its most generous"))
    rows = [("scene", "role", "max LSB", "RMS", "exact", "budget")]
    for sc, pm in r["per_scene"].items():
        rows.append((sc, "fit", str(pm["max_abs_lsb"]), f"{pm['rms_lsb']:.4f}", f"{100 * pm['exact_fraction']:.3f} %", "meets"))
    for v in r["validation"]:
        rows.append((v["scene"], "validate", str(v["max_abs_lsb"]), f"{v['rms_lsb']:.4f}",
                     f"{100 * v['exact_fraction']:.3f} %", "meets" if not v["breaks"] else "BREAKS: " + "; ".join(v["breaks"])))
    print("  per scene:")
    for row in rows:
        print("    " + " ".join(f"{c:<14}" for c in row))
    return 0


def cmd_area(args) -> int:
    from . import synth

    overrides = _design_file(args)
    check_options(args)
    d, chip = synth.chip_of_scene(args.scene, overrides, args.width, args.height)
    rows, _ = synth.report(d, chip, args.synth, args.workers, progress=_progress if args.synth else None)
    print(f"spanfx area: {args.design or 'the default design'}, the chip scene {args.scene} needs: {synth.describe(chip)}")
    head = f"  {'unit':<10} {'model GE':>10}" + (f" {'yosys GE':>10} {'yosys/model':>11} {'depth':>5}" if args.synth else "")
    print(head + "  RTL")
    tm = ts = 0.0
    for r in rows:
        line = f"  {r['unit']:<10} {r['model_ge']:>10,.0f}"
        tm += r["model_ge"]
        if args.synth:
            if r["synth_ge"] is not None:
                ratio = f"{r['synth_ge'] / r['model_ge']:.3f}" if r["model_ge"] else "-"
                line += f" {r['synth_ge']:>10,.0f} {ratio:>11} {r['depth']:>5}"
                ts += r["synth_ge"]
            else:
                line += f" {'-':>10} {'-':>11} {'-':>5}"
        print(line + f"  {r['rtl']}")
    synthed = [r for r in rows if r["synth_ge"] is not None]
    line = f"  {'total':<10} {tm:>10,.0f}"
    if args.synth:
        mt = sum(r["model_ge"] for r in synthed)
        line += (f" {ts:>10,.0f} {ts / mt if mt else 0:>11.3f} {'':>5}  yosys over the units with RTL "
                 f"(the model's {mt:,.0f} GE of them)")
    print(line)
    if args.synth:
        print(f"  gate equivalents: NAND2 and NOR2 1, INV 2/3, DFF 17/3 (Nangate 45 nm X1 cells); "
              f"depth: the longest combinational path in gates; cache: {synth.CACHE}")
    return 0


def cmd_ranges(args) -> int:
    from . import ranges
    from .outset import check_target

    check_options(args)
    if args.margin_bits < 0 or args.margin_bits > 4:
        raise UsageError(f"--margin-bits {args.margin_bits}: expected 0 to 4")
    if args.bound_lsb is not None and not (args.bound_lsb > 0 and math.isfinite(args.bound_lsb)):
        raise UsageError(f"--bound-lsb {args.bound_lsb}: expected a positive number of output LSB")
    overrides = _design_file(args)
    for sc in args.scenes:
        load_scene(sc)
    out = check_target(args.out, "ranges", ranges.FILES)
    r = ranges.run(args.scenes, overrides, args.width, args.height, args.margin_bits, args.bound_lsb,
                   progress=_progress)
    r["scenes_refs"] = args.scenes
    ranges.write(r, out)
    print(f"spanfx ranges: {len(r['registers'])} registers over {', '.join(r['scenes'])} -> {out}/ranges.md, "
          f"ranges.json, proposal.toml")
    rows = [(f, f"{r['design'][f]} -> {v['proposed']} (needs {v['needed']})") for f, v in r["integer_bits"].items()]
    if r["fraction_bits"]["design"]:
        rows += [(f, f"{r['design'][f]} -> {v}") for f, v in r["fraction_bits"]["design"].items() if v != r["design"][f]]
    else:
        rows.append(("fraction bits", r["fraction_bits"]["why"]))
    rows += [(f"check {c['scene']}", f"max {c['max_abs_lsb']} LSB, bound {c['bound_max_lsb']}, silent "
                                     f"{c['silent_error_pixels']}, wraps {sum(c['wraps'].values())}")
             for c in r["check"]]
    print(_table(rows))
    return 0


def cmd_compare(args) -> int:
    from . import compare
    from .outset import check_target

    check_options(args)
    a, b = design_mod.load_file(args.a), design_mod.load_file(args.b)
    for sc in args.scenes:
        load_scene(sc)
    out = check_target(args.out, "compare", compare.FILES)
    names = (Path(args.a).stem, Path(args.b).stem)
    if names[0] == names[1]:
        names = (str(args.a), str(args.b))
    rows = compare.run(a, b, args.scenes, args.width, args.height, progress=_progress)
    compare.write(rows, names, args.scenes, out)
    print(f"spanfx compare: {names[0]} against {names[1]} on {len(rows)} scene(s) -> {out}/compare.md, compare.json, "
          f"{', '.join(r['scene'] + '_diff.png' for r in rows)}")
    for r in rows:
        print(f"  {r['scene']}: frames differ at {r['pixels_differing']:,} of {r['pixels_drawn']:,} pixels, "
              f"by up to {r['max_code_difference']:g} codes")
        for k, label, fmt in compare.FIGURES:
            show = lambda v: "-" if v is None else fmt.format(v)
            print(f"    {label:<20} {show(r['a'][k]):>14} {show(r['b'][k]):>14}")
    return 0


def cmd_trace(args) -> int:
    import re

    from . import trace

    check_options(args)
    m = re.fullmatch(r"\s*(\d+)\s*,\s*(\d+)\s*", args.pixel or "")
    if not m:
        raise UsageError(f"--pixel {args.pixel!r}: expected X,Y (pixel column and row from the top left)")
    overrides = _design_file(args)
    t = trace.trace(args.scene, overrides, int(m[1]), int(m[2]), args.width, args.height)
    print(trace.text(t))
    if args.json:
        import json as json_mod

        print(json_mod.dumps(t, indent=1))
    return 0


def cmd_design(args) -> int:
    """Prints the default design point as a design file, every field with its range."""
    d = design_mod.default()
    print("# spanfx design point: every field with its default; a design file may set any subset.")
    print("# The frame size (width, height) is the scene's, or --width/--height: not a design field here.")
    for name, f in design_mod.fields().items():
        if name in ("width", "height"):
            continue
        rng = f"one of {', '.join(f.choices)}" if f.choices else f"{f.min:g}..{f.max:g}"
        if f.kind == "bool":
            rng = "true or false"
        if f.kind == "auto":
            rng = f'"auto" or {f.min:g}..{f.max:g}'
        print(f"\n# {f.doc} ({rng})")
        v = d[name]
        val = f'"{v}"' if isinstance(v, str) else ("true" if v is True else "false" if v is False else v)
        print(f"{name} = {val}")
    return 0


def _version() -> str:
    from . import __version__
    from .provenance import git_commit

    c = git_commit()
    return __version__ + (f" ({c})" if c else "")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="spanfx", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"spanfx {_version()}",
                   help="print the version (and the git commit when run from a checkout) and exit")
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("render", help="render a scene through the model and the reference",
                       description="Render SCENE (a built-in name or a scene file) through the bit-accurate model "
                                   "and the double reference; write images, metrics and the engine input stream.",
                       epilog="example: spanfx render teapot --design narrow.toml --out out/narrow")
    r.add_argument("scene", help="built-in scene name (see `spanfx scenes`) or a scene .toml file")
    r.add_argument("--design", help="design file (TOML) overriding fields of the default design point")
    r.add_argument("--out", help="output directory (default out/SCENE)")
    r.add_argument("--width", type=int, help="frame width in pixels (default: the scene's)")
    r.add_argument("--height", type=int, help="frame height in pixels (default: the scene's)")
    r.add_argument("--threads", type=int, default=1,
                   help="threads the model draws the frame on, in bands of rows (default 1): the same frame, ids "
                        "and counters on any number")
    r.set_defaults(func=cmd_render)
    s = sub.add_parser("scenes", help="list the built-in scenes", epilog="example: spanfx scenes")
    s.set_defaults(func=cmd_scenes)
    n = sub.add_parser("normtable", help="error and cost of each normaliser against the angle between normals",
                       description="Tabulate, for two unit vertex normals 0 to 180 degrees apart, the error each "
                                   "normaliser method leaves in the normal's length and in 8-bit diffuse and "
                                   "specular output, with its cycles and ROM bits.",
                       epilog="example: spanfx normtable --out out/normtable")
    n.add_argument("--out", default="out/normtable", help="output directory (default out/normtable)")
    n.set_defaults(func=cmd_normtable)
    pt = sub.add_parser("persptable", help="error and cost of each perspective division against the depth ratio",
                        description="Write persptable.csv, persptable.md and persptable.png: for affine "
                                    "interpolation and every perspective divider (exact, recip at several seeds and "
                                    "steps, subdivide every 4 to 64 pixels), the error in 8-bit output LSB across "
                                    "spans of 16, 64 and 256 pixels against the depth ratio between their ends, with "
                                    "the divider's cycles, pipeline depth and area.",
                        epilog="example: spanfx persptable --out out/persptable")
    pt.add_argument("--out", default="out/persptable", help="output directory (default out/persptable)")
    pt.set_defaults(func=cmd_persptable)
    v = sub.add_parser("vectors", help="write golden test vectors at every unit boundary",
                       description="Run SCENE through the model and write, per unit boundary and per unit-level "
                                   "test, a $readmemh hex file and manifest.json (docs/vectors.md); replay with "
                                   "build/spanfx-sim DIR.",
                       epilog="example: spanfx vectors quad --design narrow.toml --out out/vec_quad")
    v.add_argument("scene", nargs="?", help="built-in scene name or scene file")
    v.add_argument("--design", help="design file (TOML)")
    v.add_argument("--out", help="output directory (replaced atomically)")
    v.add_argument("--width", type=int, help="frame width in pixels (default: the scene's)")
    v.add_argument("--height", type=int, help="frame height in pixels (default: the scene's)")
    v.add_argument("--seed", type=int, default=1, help="seed of the unit-level random stimulus (default 1)")
    v.add_argument("--level", type=int, choices=(1, 2), default=1,
                   help="unit-level stimulus: 1 small (golden sets), 2 thorough")
    v.add_argument("--golden", action="store_true", help="regenerate the committed golden set (vectors/golden.toml)")
    v.set_defaults(func=cmd_vectors)
    st = sub.add_parser("stability", help="run the catalogue of stiff and extreme cases",
                        description="Run every stability case (opposite normals, slivers, zero-area and sub-pixel "
                                    "triangles, the widest screen, coordinate limits, exponents 1 to 2048, grazing "
                                    "light, saturation, bad mesh normals, closed tiling) against the default design "
                                    "and each --design; write stability.md and stability.json with verdicts.",
                        epilog="example: spanfx stability --design narrow.toml --out out/stability")
    st.add_argument("--design", action="append", help="a design file to run as well (repeatable)")
    st.add_argument("--out", default="out/stability", help="output directory (default out/stability)")
    st.set_defaults(func=cmd_stability)
    b = sub.add_parser("budget", help="error-budget report: attribution by stage, bounds, cheapest fixes",
                       description="Attribute the error of SCENE under a design to its stages (each made exact, each "
                                   "left approximate alone), show analytic bounds beside the measurements, check a "
                                   "budget and find the cheapest measured fix; write report.html (self-contained), "
                                   "report.md and report.json (docs/reports.md).",
                       epilog='example: spanfx budget teapot_phong --budget "max_abs_lsb<=1, exact_fraction>=0.99" '
                              "--out out/budget")
    b.add_argument("scene", nargs="+", help="built-in scene names or scene .toml files; several: a report per "
                                            "scene and a suite summary (suite.md) with the worst case")
    b.add_argument("--design", help="design file (TOML)")
    b.add_argument("--budget", help='conditions on metrics figures, e.g. "max_abs_lsb<=1, exact_fraction>=0.99"')
    b.add_argument("--out", default="out/budget", help="output directory (default out/budget)")
    b.add_argument("--width", type=int, help="frame width in pixels (default: the scene's)")
    b.add_argument("--height", type=int, help="frame height in pixels (default: the scene's)")
    b.add_argument("--area-source", choices=("model", "synth"), default="model",
                   help="area of the design and of each fix: the area model (default) or synthesized by Yosys "
                        "(each distinct unit once, cached in build/synth/)")
    b.set_defaults(func=cmd_budget)
    sw = sub.add_parser("sweep", help="run a design space over scenes: results, Pareto fronts, summary",
                        description="Run every design point of SPACE (a TOML design space, docs/sweeps.md) over its "
                                    "scenes, appending one row per (point, scene) to DIR/results.csv as it completes; "
                                    "an interrupted sweep resumes where it stopped. Writes results.parquet, "
                                    "pareto.csv, pareto_error_vs_cycles.png, pareto_error_vs_area.png, summary.md.",
                        epilog="example: spanfx sweep spaces/normalisers.toml --out out/sweep --workers 2")
    sw.add_argument("space", help="design space file (TOML, docs/sweeps.md)")
    sw.add_argument("--out", required=True, help="output directory: results.csv and the summary; a sweep "
                                                 "resumes there only for the same space")
    sw.add_argument("--max-points", type=int, help="refuse spaces drawing more design points than this "
                                                   "(default 100,000)")
    sw.add_argument("--restart", action="store_true",
                    help="begin again in --out, removing the previous sweep's files there (only those)")
    sw.add_argument("--scheduler", help="Dask scheduler address tcp://HOST:PORT (default: $DASK_SCHEDULER_ADDRESS, "
                                        "else local worker processes)")
    sw.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    sw.add_argument("--error", choices=("max_abs_lsb", "rms_lsb", "psnr_db"), default="max_abs_lsb",
                    help="error figure of the Pareto fronts")
    sw.set_defaults(func=cmd_sweep)
    ft = sub.add_parser("fit", help="the cheapest design that meets an error budget on a suite of scenes",
                        description="Start from a generous design, shrink each width and table while the budget "
                                    "holds on every fit scene, repeat until nothing can shrink; without --space, "
                                    "for each normaliser and power method pair, keeping the cheapest. Check the "
                                    "result on the --validate scenes; print the design and the per-scene table and "
                                    "write it as a design file (with the scenes, budget and command) for spanfx render.",
                        epilog='example: spanfx fit highlight teapot_phong --validate sphere_grid --budget "max_abs_lsb<=2"')
    ft.add_argument("scene", nargs="*", help="the scenes to fit on (built-in names or .toml files): the budget "
                                             "must hold on every one")
    ft.add_argument("--validate", nargs="+", metavar="SCENE", help="scenes the result is checked on, not fitted to")
    ft.add_argument("--suite", help="a suite file (TOML): fit = [scenes], validate = [scenes]")
    ft.add_argument("--budget", required=True,
                    help='conditions the design must meet, e.g. "max_abs_lsb<=2, exact_fraction>=0.99"')
    ft.add_argument("--minimise", choices=("area", "cycles"), default="area",
                    help="what the cheapest design minimises (default area)")
    ft.add_argument("--space", help="design space file whose axes (and base) bound the search")
    ft.add_argument("--out", help="design file to write (default out/fit/SCENE.toml)")
    ft.add_argument("--width", type=int, help="frame width in pixels (default: the scene's)")
    ft.add_argument("--height", type=int, help="frame height in pixels (default: the scene's)")
    ft.set_defaults(func=cmd_fit)
    a = sub.add_parser("area", help="area of the chip a scene needs: the model's estimate and, with --synth, yosys's",
                       description="Print the area model's estimate (rtl_model/area.h) of each unit of the chip that "
                                   "SCENE needs at the design point, and with --synth the gate-equivalent count and "
                                   "logic depth Yosys gives for the unit's RTL (rtl_model/verilog/), each distinct "
                                   "unit configuration synthesized once and cached in build/synth/.",
                       epilog="example: spanfx area narrow.toml --synth --scene highlight")
    a.add_argument("design", nargs="?", help="design file (TOML); the default design point without one")
    a.add_argument("--scene", default="teapot_phong", help="the scene whose chip is measured (default teapot_phong)")
    a.add_argument("--synth", action="store_true", help="also synthesize the units with Yosys")
    a.add_argument("--workers", type=int, help="syntheses at a time (default: the CPU count)")
    a.add_argument("--width", type=int, help="frame width in pixels (default: the scene's)")
    a.add_argument("--height", type=int, help="frame height in pixels (default: the scene's)")
    a.set_defaults(func=cmd_area)
    rg = sub.add_parser("ranges", help="register ranges over scenes, and proposed integer and fraction bits",
                        description="Record the minimum, maximum and log2 histogram of every register over the "
                                    "scenes (wrap-around registers widened), the first events of each kind, and "
                                    "propose integer bits (the range seen plus a margin) and fraction bits (the "
                                    "narrowest whose a-priori bound stays within --bound-lsb); write the proposal "
                                    "as a design file and check it by rendering.",
                        epilog="example: spanfx ranges teapot teapot_phong --width 320 --height 180 --out out/ranges")
    rg.add_argument("scenes", nargs="+", help="built-in scene names or scene .toml files")
    rg.add_argument("--design", help="design file (TOML) to start from")
    rg.add_argument("--out", default="out/ranges", help="output directory (default out/ranges)")
    rg.add_argument("--margin-bits", type=int, default=1, help="integer bits added to the range seen (default 1)")
    rg.add_argument("--bound-lsb", type=float,
                    help="the a-priori bound the fraction bits must keep, in output LSB (default: the design's own "
                         "largest bound on the first scene, so that the proposal keeps its guarantee)")
    rg.add_argument("--width", type=int, help="frame width in pixels (default: each scene's)")
    rg.add_argument("--height", type=int, help="frame height in pixels (default: each scene's)")
    rg.set_defaults(func=cmd_ranges)
    cp = sub.add_parser("compare", help="two designs side by side on scenes: figures, cycles, area, the frames' difference",
                        description="Render each scene with design A and design B; give both designs' figures "
                                    "against the reference, cycles and area side by side, and the difference "
                                    "between their frames (count, largest, a picture per scene).",
                        epilog="example: spanfx compare narrow.toml wide.toml teapot_phong highlight --out out/cmp")
    cp.add_argument("a", help="design file A (TOML)")
    cp.add_argument("b", help="design file B (TOML)")
    cp.add_argument("scenes", nargs="+", help="built-in scene names or scene .toml files")
    cp.add_argument("--out", default="out/compare", help="output directory (default out/compare)")
    cp.add_argument("--width", type=int, help="frame width in pixels (default: each scene's)")
    cp.add_argument("--height", type=int, help="frame height in pixels (default: each scene's)")
    cp.set_defaults(func=cmd_compare)
    tr = sub.add_parser("trace", help="one pixel through every unit: fixed point beside double, and where they part",
                        description="Print the value at one pixel after every unit (span DDA, normaliser, shader, "
                                    "depth, output) in the model's fixed point and in double, each stage's "
                                    "difference in output LSB, and the first stage where they part.",
                        epilog="example: spanfx trace highlight --pixel 250,200 --width 512 --height 512")
    tr.add_argument("scene", help="built-in scene name (see `spanfx scenes`) or a scene .toml file")
    tr.add_argument("--pixel", required=True, help="X,Y: the pixel's column and row from the top left")
    tr.add_argument("--design", help="design file (TOML) overriding fields of the default design point")
    tr.add_argument("--width", type=int, help="frame width in pixels (default: the scene's)")
    tr.add_argument("--height", type=int, help="frame height in pixels (default: the scene's)")
    tr.add_argument("--json", action="store_true", help="also print the trace as JSON")
    tr.set_defaults(func=cmd_trace)
    d = sub.add_parser("design", help="print the default design point as a design file",
                       epilog="example: spanfx design > my_design.toml")
    d.set_defaults(func=cmd_design)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (design_mod.DesignError, SceneError, MeshError, SpanfxError, OSError, ValueError, SynthError) as e:
        print(f"spanfx: error: {e}", file=sys.stderr)
        return 2
    except MemoryError:
        print("spanfx: error: out of memory (the scene, its meshes or the frame are too large)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("spanfx: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # a bug, not bad input: still one line and status 2, the traceback on request
        if os.environ.get("SPANFX_TRACEBACK"):
            raise
        print(f"spanfx: error: internal error: {type(e).__name__}: {e} (SPANFX_TRACEBACK=1 shows where)",
              file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
