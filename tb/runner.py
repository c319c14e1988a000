"""Build an Amaranth core to Verilog once per parameter set and run cocotb tests on it.

The per-cycle cocotb benches of the unit tests (stalls, faults, protocol checks). The Verilog and
the simulator come from the product's simulation package (:mod:`heliovision.hdl.sim.cache`,
:mod:`heliovision.hdl.sim.simulators`); builds go to ``<cache>/sim/<simulator>/<core>-<hash>[-waves]/``.
Each run prints the simulator and version it used and the seed, so that a failure can be replayed
with ``HV_SEED=<seed>``; the simulator's output goes to ``sim-<pid>.log`` in the build directory and
its last lines are part of the failure message.
"""

import hashlib
import json
import os
import pathlib
import random
import sys
import time

from heliovision.hdl.sim import cache, simulators

ROOT = pathlib.Path(__file__).resolve().parent.parent
TIMESCALE = ("1ns", "1ps")
#: cocotb's runner makes every Verilator signal public (``--public-flat-rw``), which keeps the model from
#: optimising across modules: a whole sensor simulates 3× slower and builds slower. The benches drive
#: and read only the top level's ports, so only the top module is made visible to VPI.
VERILATOR_VISIBILITY = ("--no-public-flat-rw", "--public-depth", "1")
LOG_TAIL = 40


def _tail(path):
    return "\n".join(path.read_text(errors="replace").splitlines()[-LOG_TAIL:]) if path.exists() else ""


def _have_header(name):
    dirs = [*os.environ.get("CPATH", "").split(os.pathsep), "/usr/include", "/usr/local/include"]
    return any(d and (pathlib.Path(d) / name).exists() for d in dirs)


def run(sim_name, core, factory, params, test_module, env=None, seed=None, extra_sources=(), wrap=None):
    """Simulate ``test_module``'s cocotb tests on ``factory(**params)`` under ``sim_name``.

    ``factory`` is ``"module:attr"``; ``env`` is passed to the cocotb process (tests read their
    configuration from ``HV_TEST``, a JSON object); ``extra_sources`` are hand-written Verilog files
    the top level instantiates (``hdl/sim/``); ``wrap``, a function of the core's Verilog returning
    ``(top, verilog)``, makes a hand-built module around the core the top level (a board:
    ``heliovision.hdl.sim.board``). Raises ``AssertionError`` when a test fails.
    Returns the wall time of the simulation alone (without conversion and build), in seconds.
    """
    import cocotb_tools.config
    from cocotb_tools.check_results import get_results
    from cocotb_tools.runner import get_runner

    sim = simulators.get(sim_name)
    waves = os.environ.get("HV_WAVES", "0") not in ("", "0")
    seed = int(os.environ.get("HV_SEED", seed if seed is not None else random.randrange(1 << 31)))
    if waves and sim.name == "verilator" and not _have_header("lz4.h"):
        raise simulators.SimulatorMissing(
            "WAVES=1 under Verilator writes FST, which needs the LZ4 headers: apt install liblz4-dev")
    src = cache.verilog(core, factory, params)
    top, sources = core, [src]
    if wrap:
        top, text = wrap(src.read_text())
        sources.append(src.with_name(f"{src.stem}-{top}.v"))
        part = sources[-1].with_suffix(f".{os.getpid()}.tmp")     # workers may write it at once
        part.write_text(text)
        os.replace(part, sources[-1])
    build_dir = cache.root() / "sim" / sim.name / (sources[-1].stem + ("-waves" if waves else ""))
    saved = {k: os.environ.get(k) for k in sim.env}
    os.environ.update(sim.env)
    try:
        runner = get_runner(sim.name)
        stamp = build_dir / "built-from.sha1"
        sources += map(pathlib.Path, extra_sources)
        # Lint findings are `make lint`'s business, not the simulation build's.
        args = ["-Wno-fatal", "-Wno-lint", *VERILATOR_VISIBILITY] if sim.name == "verilator" else []
        # A Verilator binary links cocotb's library by its absolute path: another virtual
        # environment sharing the cache (a second clone) must rebuild, not load a vanished one.
        libs = pathlib.Path(cocotb_tools.config.libs_dir).resolve()
        digest = hashlib.sha1(b"".join(p.read_bytes() for p in sources)
                              + str(sim).encode() + " ".join(args).encode() + str(libs).encode()).hexdigest()
        with cache.locked(build_dir / "build"):
            if not stamp.exists() or stamp.read_text() != digest:
                if sim.name == "verilator" and waves:
                    args.append("--trace-fst")
                try:
                    runner.build(sources=sources, hdl_toplevel=top, build_dir=build_dir,
                                 timescale=TIMESCALE, waves=waves, build_args=args,
                                 log_file=build_dir / "build.log")
                except (SystemExit, RuntimeError) as exc:
                    raise AssertionError(f"building {src.name} for {sim} failed:\n"
                                         + _tail(build_dir / "build.log")) from exc
                stamp.write_text(digest)
        print(f"[heliovision] {top} ({src.name}) on {sim}, seed {seed}", file=sys.stderr)
        extra = {"HV_TEST": json.dumps(env or {})}
        if str(ROOT) not in sys.path:               # cocotb passes sys.path on as PYTHONPATH
            sys.path.insert(0, str(ROOT))
        results = build_dir / f"results-{os.getpid()}.xml"
        log = build_dir / f"sim-{os.getpid()}.log"
        t0 = time.perf_counter()
        try:
            runner.test(test_module=test_module, hdl_toplevel=top, hdl_toplevel_lang="verilog",
                        build_dir=build_dir,
                        test_dir=build_dir, seed=seed, waves=waves, extra_env=extra,
                        timescale=TIMESCALE, results_xml=str(results), log_file=log)
            # Outside pytest (make bench, the --backend commands) cocotb does not check the results.
            tests, failed = get_results(results)
            if failed or not tests:
                raise SystemExit(1)
        except (SystemExit, RuntimeError) as exc:
            raise AssertionError(
                f"cocotb {test_module} failed on {sim} (seed {seed}; replay with HV_SEED={seed}); "
                f"log {log}, last lines:\n{_tail(log)}"
            ) from exc
        seconds = time.perf_counter() - t0
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    if waves:
        wave = build_dir / ("dump.fst" if sim.name == "verilator" else f"{core}.fst")
        print(f"[heliovision] waveform: {wave}", file=sys.stderr)
    return seconds
