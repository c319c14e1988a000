"""Where simulation builds live, and the Verilog of a core converted once per parameter set.

Everything a simulation builds goes below one cache directory, out of the user's working tree:
``$HV_CACHE`` if set, else ``$XDG_CACHE_HOME/heliovision`` (``~/.cache/heliovision``). Names carry a
hash of the parameters and of the gateware sources, so an edited core is never simulated from a
stale file, and concurrent processes (pytest-xdist workers, two commands) build each file once.
"""

import contextlib
import fcntl
import functools
import hashlib
import importlib
import json
import os
import pathlib

from heliovision.hdl.verilog import to_verilog

#: The folder of the gateware: its sources (Python and hand-written Verilog) key every build.
HDL = pathlib.Path(__file__).resolve().parent.parent


def root():
    """The cache directory (created on first use)."""
    env = os.environ.get("HV_CACHE")
    if env:
        path = pathlib.Path(env).expanduser()
    else:
        base = os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache"
        path = pathlib.Path(base) / "heliovision"
    path.mkdir(parents=True, exist_ok=True)
    return path.resolve()


@contextlib.contextmanager
def locked(path):
    """Hold an exclusive lock named after ``path`` (a sibling ``.lock`` file) for the block."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        yield


@functools.cache
def hdl_digest():
    """Hash of every gateware source file, Python and Verilog."""
    h = hashlib.sha1()
    for path in sorted([*HDL.rglob("*.py"), *HDL.rglob("*.v")]):
        h.update(path.relative_to(HDL).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def config_name(core, params):
    """Stable ``<core>-<hash>`` name of a parameter set and of the gateware it is built from."""
    key = json.dumps(params, sort_keys=True, default=repr) + hdl_digest()
    return f"{core}-{hashlib.sha1(key.encode()).hexdigest()[:10]}"


def factory(spec):
    """The callable named by ``"package.module:attr"``."""
    module, _, attr = spec.partition(":")
    return getattr(importlib.import_module(module), attr)


def verilog(core, spec, params, describe=None):
    """Path of the Verilog of ``factory(spec)(**params)`` with top module ``core``, converted once.

    ``spec`` is ``"package.module:attr"``; a spec outside the gateware (a test's deliberately broken
    core) is part of the name, so it never shares a file with the real core. With ``describe``, a
    function of the component returning JSON data, that data is kept beside the Verilog (same name,
    ``.json``) from the one instance converted, and returned as the second of a pair.
    """
    module = pathlib.Path(importlib.import_module(spec.partition(":")[0]).__file__).resolve()
    outside = "" if HDL in module.parents else hashlib.sha1(module.read_bytes()).hexdigest()
    name = config_name(core, {"params": params, "factory": spec, "outside": outside})
    path = root() / "verilog" / f"{name}.v"
    side = path.with_suffix(".json")
    with locked(path):
        if not path.exists() or (describe and not side.exists()):
            component = factory(spec)(**params)
            if describe:
                side.write_text(json.dumps(describe(component)))
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(to_verilog(component, core))
            tmp.replace(path)
    return (path, json.loads(side.read_text())) if describe else path
