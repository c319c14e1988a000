"""SRAM controller with the SRAM model: scoreboarded random traffic on both ports, reset recovery."""

import cocotb
import numpy as np
import pytest

from heliovision.hdl.model.sram import port_reads
from heliovision.hdl.sim import ZBT_SRAM
from heliovision.hdl.sim.harness import SRAMBoardSystem
from heliovision.hdl.zbt import ZBTBus
from tb import runner

ADDR_BITS = 16                  # the harness's model size in tests (the controller is the same)


def traffic(seed, count, base, span, write_fraction=0.5):
    """Random requests of one port inside ``[base, base + span)`` (ports use disjoint ranges)."""
    rng = np.random.default_rng(seed)
    return {
        "addr": base + rng.integers(0, span, count), "data": rng.integers(0, 1 << 32, count),
        "be": rng.integers(0, 16, count), "we": rng.random(count) < write_fraction,
    }


async def _run(dut):
    from heliovision.hdl.sim.payload import pack
    from heliovision.hdl.sram import SRAMRequest
    from tb.coretb import CoreTB, config, report
    from tb.scoreboard import compare_values

    cfg = config()
    rng = np.random.default_rng(cfg["seed"])
    latency = int(rng.integers(1, 5)) if cfg["latency"] == "random" else cfg["latency"]
    dut._log.info(f"SRAM latency {latency}")
    tb = CoreTB(dut, cfg["pattern"], cfg["seed"], sources=("a__req", "b__req"), sinks=("a__resp", "b__resp"))
    dut.latency.value = latency
    layout = SRAMRequest(ADDR_BITS)
    span = cfg["span"]
    memory = [{}, {}]                              # what each port wrote, in its own range
    phases = [("reset", cfg["count"] // 2)] if cfg.get("reset_mid_traffic") else []
    phases.append(("check", cfg["count"]))
    for j, (phase, count) in enumerate(phases):
        await tb.reset()
        # Each phase and port has its own address range: the SRAM keeps its contents over a reset.
        reqs = [traffic(cfg["seed"] * 10 + 2 * j + p, count, (2 * j + p) * span, span, cfg["writes"])
                for p in (0, 1)]
        words = {f"{p}__req": pack(layout, **r) for p, r in zip("ab", reqs)}
        if phase == "reset":                       # interrupt this traffic half-way, then reset
            await tb.stream(words, {"a__resp": (32, None), "b__resp": (32, None)}, timeout=10**6,
                            limit=count // 2)
            continue
        expected = [port_reads(r, mem) for r, mem in zip(reqs, memory)]
        got = await tb.stream(words, {"a__resp": (32, len(expected[0])), "b__resp": (32, len(expected[1]))},
                              timeout=40 * count + 1000)
        for p, exp in zip("ab", expected):
            resp = got[f"{p}__resp"]["value"]
            if cfg.get("corrupt") and p == "a":
                resp = resp.copy()
                resp[len(resp) // 2] ^= 1
            bad = np.flatnonzero(resp != exp)
            if len(bad):
                k = int(bad[0])
                raise AssertionError(f"port {p}: {len(bad)} wrong read(s); first is read {k}: "
                                     f"expected {exp[k]:#010x}, got {int(resp[k]):#010x}")
            reads, writes = int((~reqs["ab".index(p)]["we"]).sum()), int(reqs["ab".index(p)]["we"].sum())
            compare_values(f"{p}_reads", reads, int(getattr(dut, f"{p}_reads").value))
            compare_values(f"{p}_writes", writes, int(getattr(dut, f"{p}_writes").value))
    cyc = tb.transfer_cycles
    if cfg.get("fair"):
        check_round_robin(cyc, {p: int(getattr(dut, f"{p}_stalls").value) for p in "ab"})
    lat = {}
    for p in "ab":
        read_at = np.array(cyc[f"{p}__req"])[~reqs["ab".index(p)]["we"]]
        lat[p] = np.array(cyc[f"{p}__resp"]) - read_at
    total = sum(int(getattr(dut, f"{p}_{k}").value) for p in "ab" for k in ("reads", "writes"))
    span_cycles = max(max(cyc["a__req"]), max(cyc["b__req"])) - min(cyc["a__req"][0], cyc["b__req"][0]) + 1
    if cfg.get("board") and int(dut.sram_faults.value):
        raise AssertionError(f"the ZBT part saw {int(dut.sram_faults.value)} bus fault(s): "
                             "write data with x or z bits, or a second driver on DQ")
    report(tb, latency_setting=latency, accesses_per_cycle=total / span_cycles,
           **{f"{p}_read_latency_{s}": float(getattr(np, s)(lat[p])) for p in "ab" for s in ("mean", "max")})


def check_round_robin(cycles, stalls):
    """Each request's wait for its grant, from the transfer cycles of sources that never pause.

    Such a source offers word i from the cycle after word i - 1 was taken (word 0 from cycle 1), so
    the cycles between are the wait; docs/sram.md promises a grant within 2 cycles (a wait of at most
    1) to a port that stays eligible, and the stall counters must add up to the waits.
    """
    for p in "ab":
        taken = np.array(cycles[f"{p}__req"])
        wait = np.diff(taken, prepend=0) - 1
        worst = int(wait.argmax())
        if wait[worst] > 1:
            raise AssertionError(f"port {p}: request {worst} waited {wait[worst]} cycles for its grant "
                                 f"(docs/sram.md: granted within 2 cycles)")
        if stalls[p] != int(wait.sum()):
            raise AssertionError(f"port {p}: {p}_stalls is {stalls[p]}, the requests waited "
                                 f"{int(wait.sum())} cycles")


run_sram = cocotb.test()(_run)


def _sim(sim, **cfg):
    runner.run(sim, "sram_system", "heliovision.hdl.sim.harness:SRAMSystem", {"addr_bits": ADDR_BITS},
               "tb.test_sram", env={"span": 64, "writes": 0.5, "count": 600, **cfg}, extra_sources=[ZBT_SRAM])


def _board(sim, factory="heliovision.hdl.sim.harness:SRAMBoardSystem", **cfg):
    """The controller through the board wrapper (``hdl/zbt.py``) on the part's model with a shared bus."""
    from heliovision.hdl.sim import ZBT_DEVICE, board

    runner.run(sim, "sram_board_system", factory, {"addr_bits": ADDR_BITS}, "tb.test_sram",
               env={"span": 64, "writes": 0.5, "count": 600, "latency": ZBTBus.LATENCY, "board": True, **cfg},
               extra_sources=[ZBT_DEVICE], wrap=lambda v: board.with_zbt_device(v, "sram_board_system", ADDR_BITS))


def test_model_applies_byte_enables_in_order():
    mem = {}
    reqs = {"addr": [3, 3, 3, 4], "data": [0x11223344, 0xAABBCCDD, 0, 0], "be": [0xF, 0b0101, 0, 0],
            "we": [True, True, False, False]}
    assert port_reads(reqs, mem).tolist() == [0x11BB33DD, 0]


@pytest.mark.parametrize("pattern", ["none", "random", "bursty", "heavy"])
def test_rtl_random_traffic(sim, pattern):
    _sim(sim, pattern=pattern, latency="random", seed=41 + len(pattern))


@pytest.mark.parametrize("latency", [1, 4])
def test_rtl_latency_extremes(sim, latency):
    _sim(sim, pattern="random", latency=latency, seed=50 + latency)


def test_rtl_recovers_from_reset_mid_traffic(sim):
    _sim(sim, pattern="random", latency=3, seed=55, reset_mid_traffic=True)


def test_rtl_round_robin_serves_both_ports(sim):
    """Both ports request on every cycle and take every response: they must alternate."""
    _sim(sim, pattern="none", latency=3, seed=57, count=300, fair=True)


def test_scoreboard_catches_corrupted_read(sim):
    with pytest.raises(AssertionError, match="failed"):
        _sim(sim, pattern="none", latency=3, seed=56, corrupt=True)


@pytest.mark.parametrize("pattern, writes", [("none", 0.5), ("random", 0.5), ("heavy", 0.2)])
def test_rtl_board_shared_bus(sim, pattern, writes):
    """Random reads and writes of both ports, back to back in any order, through the tristate bus:
    every read right, and the part never sees undefined write data or a second driver."""
    _board(sim, pattern=pattern, writes=writes, seed=60 + len(pattern))


def test_rtl_board_catches_a_late_write(sim):
    """Write data one cycle late on the bus: the part's writes take the wrong data, and the
    scoreboard sees it (so the timing of the wrapper is what the test checks)."""
    with pytest.raises(AssertionError, match="failed"):
        _board(sim, factory="tb.test_sram:LateWriteBoard", pattern="none", seed=61)


class _LateWriteBus(ZBTBus):
    WRITE_DELAY = 3


class LateWriteBoard(SRAMBoardSystem):
    """The board with its write data one cycle late (a deliberately broken wrapper)."""

    wrapper = _LateWriteBus
