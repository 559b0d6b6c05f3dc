"""The cocotb scoreboard of the RTL units (run inside the simulator by pyharness/rtl.py).

A job (JSON, $SPANFX_RTL_JOB) lists configuration writes, then the input transfers (ports
in_<name>) and the output transfers the C model recorded (ports out_<name>): two streams, so a
unit may give one output per input or many (the span DDA, a pixel per clock for one span). The
driver offers each input with in_valid after a random gap and holds it until in_ready; the
monitor lowers out_ready at random (back-pressure) and compares each accepted output, in order,
with the next expected one. Any latency works: nothing is assumed but the order. The first
mismatch is written to $SPANFX_RTL_REPORT: unit, file, record, field, expected and actual; a
pass writes "PASS <cycles>".
"""

from __future__ import annotations

import json
import os
import random

import cocotb
from cocotb.clock import Clock
from cocotb.triggers import ReadOnly, RisingEdge


def _signed(v: int, bits: int) -> int:
    return v - (1 << bits) if bits and v >> (bits - 1) & 1 else v


def _report(text: str) -> None:
    path = os.environ.get("SPANFX_RTL_REPORT")
    if path:
        with open(path, "w") as f:
            f.write(text + "\n")


@cocotb.test()
async def scoreboard(dut):
    job = json.load(open(os.environ["SPANFX_RTL_JOB"]))
    rng = random.Random(int(os.environ.get("RANDOM_SEED", "1")))
    gap, ready = float(job.get("gap", 0.3)), float(job.get("ready", 0.7))
    inputs, items = job["inputs"], job["outputs"]
    cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())
    dut.rst.value = 1
    dut.in_valid.value = 0
    dut.out_ready.value = 0
    for _ in range(3):
        await RisingEdge(dut.clk)
    dut.rst.value = 0
    # configuration writes (tables, registers), one per clock, then every write enable low
    for w in job.get("config", []):
        for port, v in w.items():
            getattr(dut, port).value = v
        await RisingEdge(dut.clk)
    for port in {p for w in job.get("config", []) for p in w if p.endswith("_we")}:
        getattr(dut, port).value = 0
    in_ports = sorted({p for it in inputs for p in it})
    out_ports = sorted({p for it in items for p in it["out"]})
    outs = {p: getattr(dut, f"out_{p}") for p in out_ports}
    ins = {p: getattr(dut, f"in_{p}") for p in in_ports}
    k_in = k_out = cycles = idle = 0
    holding = False
    error = None
    accepted, produced = [], []   # the cycle of each input taken and each output given
    await RisingEdge(dut.clk)
    while k_out < len(items):
        # the writes of this cycle: an input offered (held until taken), ready at random
        if k_in < len(inputs) and (holding or rng.random() >= gap):
            for p, v in inputs[k_in].items():
                ins[p].value = v & ((1 << len(ins[p])) - 1)
            dut.in_valid.value = 1
            holding = True
        else:
            dut.in_valid.value = 0
        dut.out_ready.value = 1 if rng.random() < ready else 0
        await ReadOnly()
        cycles += 1
        if holding and int(dut.in_ready.value):
            k_in += 1
            holding = False
            accepted.append(cycles)
        if int(dut.out_valid.value) and int(dut.out_ready.value):
            idle = 0
            it = items[k_out]
            for p in out_ports:
                if p not in it["out"]:
                    continue
                bits = it.get("mask", {}).get(p, len(outs[p]))
                got = int(outs[p].value) & ((1 << bits) - 1)
                want = it["out"][p] & ((1 << bits) - 1)
                if got != want:
                    where = it.get("where", "")
                    error = (f"{job['unit']}: MISMATCH {job['file']} record {it['rec']} (line {it['rec'] + 1})"
                             f"{' ' + where if where else ''}: field {p} expected {want:#x} ({_signed(want, bits)}) "
                             f"actual {got:#x} ({_signed(got, bits)})")
                    break
            if error:
                break
            k_out += 1
            produced.append(cycles)
        else:
            idle += 1
            if idle > 100000:
                error = f"{job['unit']}: no output for 100000 cycles after {k_out} of {len(items)} ({job['file']})"
                break
        await RisingEdge(dut.clk)
    if error:
        _report(error)
        raise AssertionError(error)
    # latency: from the first input taken to the first output given; the initiation interval
    # over the run (meaningful when the job runs without gaps or back-pressure)
    latency = produced[0] - accepted[0] if produced and accepted else 0
    ii = (produced[-1] - produced[0]) / (len(produced) - 1) if len(produced) > 1 else 0.0
    _report(f"PASS {cycles} {latency} {ii:.6f}")
