"""Hovering footage over the shipped photographs of real ground (``tb/footage.py``): our drift against
OpenCV's LK pipeline, issue 13's footage target (valid on ≥ 95 % of OpenCV's valid pairs, the
centre's motion within 0.25 px of OpenCV's, median)."""

from tb import footage, images

PAIRS = 60
#: Condition name → (camera blur σ px, contrast), at 320×240.
CONDITIONS = {"soft": (2.0, 1.0), "dull": (2.0, 0.3), "blurred": (3.0, 0.3)}

FIGURES = {}
for _p in images.PHOTOS:
    for _c, (_b, _k) in CONDITIONS.items():
        FIGURES[f"footage.{_p}.{_c}.valid_share"] = (
            f"{_p}, blur σ {_b} px, contrast {_k}, {PAIRS} pairs: share of OpenCV's valid pairs ours has valid")
        FIGURES[f"footage.{_p}.{_c}.median_diff_px"] = "  median |our centre motion − OpenCV's|, px"
        FIGURES[f"footage.{_p}.{_c}.ours_err_px"] = "  our median error against the truth, px"
        FIGURES[f"footage.{_p}.{_c}.lk_err_px"] = "  OpenCV's median error against the truth, px"


def run():
    out = {}
    for p in images.PHOTOS:
        for c, (blur, contrast) in CONDITIONS.items():
            res = footage.compare(footage.hover_sequence(p, PAIRS, seed=2, blur=blur, contrast=contrast))
            for key in ("valid_share", "median_diff_px", "ours_err_px", "lk_err_px"):
                out[f"footage.{p}.{c}.{key}"] = res[key]
    return out
