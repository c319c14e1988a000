"""Template-matching correlator: cycles per feature for each organisation, sustainable feature counts,
block RAMs per group (Yosys, Virtex-4) and the golden model's speed."""

import time

import numpy as np

from heliovision.hdl.model import harris, matcher
from heliovision.hdl.sim import ZBT_SRAM
from tb import images
from tb.bench.simulate import measure
from tb.synth import synthesise

CLOCK = 100e6
# (4, 3): the default sensor's correlator; (4, 6): that of the sensor's PAPER_60FPS configuration
ORGANISATIONS = [(4, g) for g in (1, 2, 3, 4, 6)] + [(8, 1)] + [(16, g) for g in (1, 2, 3, 4)]
FIGURES = {}
for _l, _g in ORGANISATIONS:
    FIGURES[f"matcher.l{_l}_g{_g}.cycles_per_feature"] = (
        f"{_g} group(s) of {_l} lanes: cycles per feature, pair taken to last match, writer idle")
    FIGURES[f"matcher.l{_l}_g{_g}.features_30fps"] = "  features per frame sustainable at 30 fps, 100 MHz"
    FIGURES[f"matcher.l{_l}_g{_g}.features_60fps"] = "  the same at 60 fps"
for _l in (4, 8, 16):
    FIGURES[f"matcher.l{_l}.cycles_per_feature_per_group"] = f"{_l} lanes: cycles per feature of one group"
    for _k in ("ramb16", "lut", "ff", "dsp48"):
        FIGURES[f"matcher.l{_l}.{_k}_per_group"] = f"  {_k.upper()} per group (Yosys synth_xilinx xc4v)"
FIGURES["matcher.model_s_2000_vga"] = "golden model: 2,000 features on a 640x480 pair, seconds"

SIZE = [240, 160]
FEATURES = 80


def run():
    out = {}
    for lanes, groups in ORGANISATIONS:
        r = measure("verilator", "matcher_system", "heliovision.hdl.sim.harness:MatcherSystem",
                    {"width": SIZE[0], "height": SIZE[1], "groups": groups, "lanes": lanes,
                     "buffer_depth": 8192},
                    "tb.test_matcher_rtl", size=SIZE, buffer_depth=8192, frames=2, max_features=FEATURES,
                    pattern="none", latency=3, seed=1, extra_sources=[ZBT_SRAM])
        cpf = r["cycles"] / r["features"]
        key = f"matcher.l{lanes}_g{groups}"
        out[f"{key}.cycles_per_feature"] = cpf
        out[f"{key}.features_30fps"] = int(CLOCK / 30 / cpf)
        out[f"{key}.features_60fps"] = int(CLOCK / 60 / cpf)
        if groups == 1:
            out[f"matcher.l{lanes}.cycles_per_feature_per_group"] = cpf
    for lanes in (4, 8, 16):
        from heliovision.hdl.ssd_group import SSDGroup

        cells = synthesise(f"ssd_group{lanes}", SSDGroup(lanes))
        for k in ("ramb16", "lut", "ff", "dsp48"):
            out[f"matcher.l{lanes}.{k}_per_group"] = cells[k]
    a = images.make("texture", 480, 640, 1)
    b = np.roll(a, (2, -3), axis=(0, 1))
    feats = harris.features(a)
    feats = feats[np.linspace(0, len(feats) - 1, 2000).astype(int)] if len(feats) >= 2000 else \
        np.resize(feats, 2000)
    t0 = time.perf_counter()
    matcher.match(a, b, feats)
    out["matcher.model_s_2000_vga"] = time.perf_counter() - t0
    return out
