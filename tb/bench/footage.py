"""Hovering footage over the shipped photographs of real ground (``tb/footage.py``): our drift against
OpenCV's LK pipeline, issue 13's footage target (valid on ≥ 95 % of OpenCV's valid pairs, the
centre's motion within 0.25 px of OpenCV's, median), and its clustering check (one textured patch)."""

from heliovision.sw.budget import PAPER_FEATURES
from tb import footage, images

PAIRS = 60
#: Condition name → (camera blur σ px, contrast, one textured patch), at 320×240.
CONDITIONS = {"soft": (2.0, 1.0, False), "dull": (2.0, 0.3, False), "blurred": (3.0, 0.3, False),
              "patch": (1.0, 0.3, True)}
#: The patch runs at the paper's density (2,636 per 640×480), which the patch alone can give: drift's
#: default of 2,636 takes features from the dull ground too.
PATCH_TARGET = PAPER_FEATURES * footage.W * footage.H // (640 * 480)

FIGURES = {}
for _p in images.PHOTOS:
    for _c, (_b, _k, _patch) in CONDITIONS.items():
        where = f"blur σ {_b} px, contrast {_k}"
        if _patch:
            where = f"{where} outside one textured patch (there 3 px softer too), budget {PATCH_TARGET}"
        FIGURES[f"footage.{_p}.{_c}.valid_share"] = (
            f"{_p}, {where}, {PAIRS} pairs: share of OpenCV's valid pairs ours has valid")
        FIGURES[f"footage.{_p}.{_c}.median_diff_px"] = "  median |our centre motion − OpenCV's|, px"
        FIGURES[f"footage.{_p}.{_c}.ours_err_px"] = "  our median error against the truth, px"
        FIGURES[f"footage.{_p}.{_c}.lk_err_px"] = "  OpenCV's median error against the truth, px"
        FIGURES[f"footage.{_p}.{_c}.ours_rot_err_deg"] = "  our median rotation error, degrees"
        FIGURES[f"footage.{_p}.{_c}.lk_rot_err_deg"] = "  OpenCV's median rotation error, degrees"


def run():
    out = {}
    for p in images.PHOTOS:
        for c, (blur, contrast, patch) in CONDITIONS.items():
            seq = footage.hover_sequence(p, PAIRS, seed=2, blur=blur, contrast=contrast, patch=patch)
            res = footage.compare(seq, PATCH_TARGET if patch else PAPER_FEATURES)
            for key in ("valid_share", "median_diff_px", "ours_err_px", "lk_err_px", "ours_rot_err_deg",
                        "lk_rot_err_deg"):
                out[f"footage.{p}.{c}.{key}"] = res[key]
    return out
