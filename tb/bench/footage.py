"""Hovering footage over the shipped photographs of real ground (``tb/footage.py``): our drift against
OpenCV's LK pipeline, issue 13's footage target (valid on ≥ 95 % of OpenCV's valid pairs, the
centre's motion within 0.25 px of OpenCV's, median), and its clustering check (one textured patch).

``make bench BENCH=footage FOOTAGE=video.mp4`` (or a directory or glob of images) also compares the
two on the user's own footage, made to fit 320×240, where there is no truth: the share of OpenCV's
valid pairs ours has valid and the distance between the two.
"""

import os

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

#: The user's footage (``FOOTAGE``), if given.
USER = os.environ.get("FOOTAGE") or None
if USER:
    FIGURES["footage.user.lk_valid"] = f"{USER} (at most 300 frames, fitted to 320x240): pairs OpenCV has valid"
    FIGURES["footage.user.valid_share"] = "  share of those ours has valid"
    FIGURES["footage.user.median_diff_px"] = "  median |our centre motion − OpenCV's|, px"


def run():
    out = {}
    for p in images.PHOTOS:
        for c, (blur, contrast, patch) in CONDITIONS.items():
            seq = footage.hover_sequence(p, PAIRS, seed=2, blur=blur, contrast=contrast, patch=patch)
            res = footage.compare(seq.frames, seq.truth, PATCH_TARGET if patch else PAPER_FEATURES)
            for key in ("valid_share", "median_diff_px", "ours_err_px", "lk_err_px", "ours_rot_err_deg",
                        "lk_rot_err_deg"):
                out[f"footage.{p}.{c}.{key}"] = res[key]
    if USER:
        res = footage.compare(footage.user_footage(USER))
        out.update({f"footage.user.{key}": res[key] for key in ("lk_valid", "valid_share", "median_diff_px")})
    return out
