"""``heliovision demo``: the paper's experiments (Fig. 5 drift, Fig. 6 target), rendered and run here."""

import os

from heliovision.sw.backend import BACKENDS

NAME = "demo"
HELP = "render the paper's drift and target experiments, run the sensor and the processor loop on them, report"

#: The paper's figures (§VI.D, §VI.E): accumulated error of each drift test in %, re-entry error in px.
PAPER = {"rotation": 6.29, "scale": 2.69, "translation": 2.0, "reentry_px": 12.0}
#: What each experiment accumulates, for the table.
MEASURE = {"rotation": ("accumulated rotation Σθ", "deg"), "scale": ("accumulated scale change Σ|s−1|", ""),
           "translation": ("accumulated x translation Σ|dx|", "px")}
#: The smallest ground the views fit in: the scale run's widest view is 1.02³⁴ ≈ 1.96 × 640×480.
MIN_GROUND = 1300


def add_arguments(parser):
    parser.add_argument("--out", metavar="DIR", default="build/demo",
                        help="folder for report.md, fig5.png, fig6.png, results.json (default build/demo)")
    parser.add_argument("--backend", choices=BACKENDS, default="model", help="the sensor's backend (default model)")
    parser.add_argument("--ground", metavar="IMAGE",
                        help="a photograph of the ground to fly over (default: a procedural ground)")
    parser.add_argument("--seed", type=int, default=0, help="ground and sensor-noise seed (default 0)")
    parser.add_argument("--size", default="640x480", metavar="WxH",
                        help="frame size (default the paper's 640x480; smaller runs faster)")
    parser.add_argument("--pairs", type=int, metavar="N",
                        help="only the first N frame pairs of each drift test, N frames of the target run "
                             "(default: all)")
    parser.add_argument("--jobs", type=int, default=min(4, os.cpu_count() or 1),
                        help="experiments run in parallel (default: up to 4, one per core)")
    parser.add_argument("--quiet", action="store_true", help="no progress line on stderr")


def _size(text):
    from heliovision.hdl.limits import MAX_HEIGHT, MAX_WIDTH
    from heliovision.hdl.model import matcher
    from heliovision.sw.cli import CommandError

    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise CommandError(f"--size {text!r}: expected WxH, e.g. 640x480") from None
    if not (matcher.SW * 2 <= w <= MAX_WIDTH and matcher.SH * 2 <= h <= MAX_HEIGHT):
        raise CommandError(f"--size {w}x{h}: the demo takes {matcher.SW * 2}..{MAX_WIDTH} x "
                           f"{matcher.SH * 2}..{MAX_HEIGHT}")
    return w, h


def load_ground(path, seed):
    """The ground texture: a photograph (enlarged to :data:`MIN_GROUND` if smaller), or procedural."""
    import cv2

    from heliovision.sw import scenes
    from heliovision.sw.imageio import load_rgb

    if path is None:
        return scenes.ground(2048, seed)
    img = load_rgb(path)
    side = min(img.shape[:2])
    if side < MIN_GROUND:
        f = MIN_GROUND / side
        img = cv2.resize(img, (int(round(img.shape[1] * f)), int(round(img.shape[0] * f))),
                         interpolation=cv2.INTER_CUBIC)
    return img


def _frames(frames, queue):
    for f in frames:
        yield f
        if queue is not None:
            queue.put(1)


def drift_experiment(name, texture, size, pairs, backend, seed, queue=None):
    """One Fig. 5 test: render, run sensor and loop, and compare with the truth. A dict."""
    import numpy as np

    from heliovision.sw import drift, processor, scenes, sensor

    w, h = size
    truth = scenes.motions(name)[:pairs]
    seq = scenes.drift_sequence(name, texture, scenes.Camera(seed=seed), len(truth), w, h, seed)
    settings = processor.Settings(target=False)
    results = list(processor.process(_frames(seq.frames, queue), sensor.Config(), settings, backend))
    rows = [r.drift for r in results[1:]]
    est = [None if not p.valid else p.similarity for p in rows]

    def quantity(s):
        if s is None:
            return 0.0
        if name == "rotation":
            return s.rotation_deg
        if name == "scale":
            return abs(s.scale - 1)
        return abs(drift.centre_shift(s, w, h)[0])

    def signed(s):            # what Fig. 5 draws: the motion itself, accumulated
        if s is None:
            return 1.0 if name == "scale" else 0.0
        return s.rotation_deg if name == "rotation" else s.scale if name == "scale" else drift.centre_shift(s, w, h)[0]

    accumulate = np.cumprod if name == "scale" else np.cumsum
    q_est = np.array([quantity(s) for s in est])
    q_true = np.array([quantity(s) for s in seq.truth])
    total_est, total_true = float(q_est.sum()), float(q_true.sum())
    return {
        "name": name, "pairs": len(rows), "frame_size": [w, h],
        "valid_pairs": sum(p.valid for p in rows), "invalid_pairs": sum(not p.valid for p in rows),
        "invalid_reasons": sorted({p.reason for p in rows if not p.valid}),
        "measure": MEASURE[name][0], "unit": MEASURE[name][1],
        "true_total": total_true, "estimated_total": total_est,
        "error_pct": 100 * abs(total_est - total_true) / total_true,
        "step_error_pct": 100 * float(np.abs(q_est - q_true).sum()) / total_true,
        "paper_error_pct": PAPER[name],
        "features_median": float(np.median([p.features for p in rows])),
        "used_median": float(np.median([p.gates["ok"] for p in rows])),
        "inliers_median": float(np.median([p.inliers for p in rows])),
        "series": {"estimated": accumulate([signed(s) for s in est]).tolist(),
                   "true": accumulate([signed(s) for s in seq.truth]).tolist()},
    }


def target_experiment(texture, size, pairs, backend, seed, queue=None):
    """The Fig. 6 run: render the two dots, run sensor and loop, measure the error at re-entry. A dict."""
    import numpy as np

    from heliovision.sw import processor, scenes, sensor

    w, h = size
    path = scenes.fig6_path() * [w / scenes.WIDTH, h / scenes.HEIGHT]
    if pairs is not None and pairs < len(path):     # fewer frames, the same path: faster motion
        path = path[np.round(np.linspace(0, len(path) - 1, pairs)).astype(int)]
    seq = scenes.target_sequence(texture, scenes.Camera(seed=seed), path, w, h, seed)
    results = list(processor.process(_frames(seq.frames, queue), sensor.Config(), processor.Settings(), backend))
    rows = [processor.target_dict(r.target, r.dots) for r in results]
    seen = np.array([r["red"]["raw"] is not None for r in rows])
    est = np.array([r["red"]["filtered"] if r["red"]["filtered"] is not None else (np.nan, np.nan) for r in rows])
    err = np.linalg.norm(est - seq.red, axis=1)
    out = {"frames": len(rows), "frame_size": [w, h], "paper_reentry_px": PAPER["reentry_px"],
           "red_seen": int(seen.sum()), "valid_frames": sum(r["valid"] for r in rows),
           "red_error_median_px": float(np.nanmedian(err[seen])) if seen.any() else None,
           "cyan_error_median_px": float(np.nanmedian(np.linalg.norm(
               np.array([r["cyan"]["filtered"] or (np.nan, np.nan) for r in rows]) - seq.cyan, axis=1)))}
    gone = np.nonzero(~seen)[0]
    gone = gone[gone > 0]
    if len(gone) and gone[-1] + 1 < len(rows) and seen[: gone[0]].any():
        back = int(gone[-1] + 1)
        # The estimate coasted while the dot was away; at re-entry it is compared with where the dot is.
        out.update({"absent_from": int(gone[0]), "reentry_frame": back, "absent_frames": int(len(gone)),
                    "coasting_error_px": float(err[back - 1]), "reentry_error_px": float(err[back]),
                    "reentry_error_10_frames_px": float(np.nanmax(err[back:back + 10])),
                    "reentry_status": rows[back]["red"]["status"]})
    else:
        out["reentry_frame"] = None
    out["series"] = {"rows": rows, "true_red": seq.red.tolist(), "true_cyan": seq.cyan.tolist()}
    return out


def _work(job):
    kind, args = job
    return drift_experiment(*args) if kind != "target" else target_experiment(*args)


def run(args):
    import time

    from heliovision.sw.cli import CommandError
    from heliovision.sw.commands.drift import write_file
    from heliovision.sw.progress import Progress
    from heliovision.sw.scenes import EXPERIMENTS, fig6_path, motions

    size = _size(args.size)
    if args.pairs is not None and args.pairs < 2:
        raise CommandError("--pairs must be at least 2")
    if args.jobs < 1:
        raise CommandError("--jobs must be at least 1")
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise CommandError(f"--out {args.out}: exists and is not a directory")
    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as exc:
        raise CommandError(f"--out {args.out}: cannot create it: {exc.strerror or exc}") from None
    t0 = time.perf_counter()
    texture = load_ground(args.ground, args.seed)
    target_frames = min(len(fig6_path()), args.pairs or len(fig6_path()))
    total = sum(len(motions(n)[:args.pairs]) + 1 for n in EXPERIMENTS) + target_frames
    jobs = [("target", (texture, size, args.pairs, args.backend, args.seed))]
    jobs += [(n, (n, texture, size, args.pairs, args.backend, args.seed)) for n in EXPERIMENTS]
    bar = Progress(NAME, total, args.quiet)
    try:
        results = _run_jobs(jobs, args.jobs, bar)
    except ValueError as exc:           # a backend the sensor does not run yet
        raise CommandError(str(exc)) from None
    finally:
        bar.close()
    drift = {r["name"]: r for r in results[1:]}
    target = results[0]
    seconds = time.perf_counter() - t0
    out = {"out": args.out, "backend": args.backend, "ground": args.ground or f"procedural (seed {args.seed})",
           "frame_size": list(size), "seconds": round(seconds, 1), "frames": total,
           "drift": {n: {k: v for k, v in r.items() if k != "series"} for n, r in drift.items()},
           "target": {k: v for k, v in target.items() if k != "series"}}
    _figures(args.out, drift, target)
    write_file(os.path.join(args.out, "results.json"), _json(out), "results")
    write_file(os.path.join(args.out, "report.md"), report(out), "report")
    return out


class _Tick:
    """Stands for the progress queue when the experiments run in this process."""

    def __init__(self, bar):
        self.bar = bar

    def put(self, _):
        self.bar.update()


def _run_jobs(jobs, n, bar):
    if n == 1:
        return [_work((kind, (*a, _Tick(bar)))) for kind, a in jobs]
    import concurrent.futures
    import multiprocessing
    from queue import Empty

    with multiprocessing.Manager() as manager:
        queue = manager.Queue()
        with concurrent.futures.ProcessPoolExecutor(min(n, len(jobs))) as pool:
            futures = [pool.submit(_work, (kind, (*a, queue))) for kind, a in jobs]
            while not all(f.done() for f in futures):
                try:
                    queue.get(timeout=0.2)
                    bar.update()
                except Empty:
                    pass
            return [f.result() for f in futures]


def _json(obj):
    import json

    return json.dumps(obj, indent=1, sort_keys=True) + "\n"


def _figures(folder, drift, target):
    import numpy as np

    from heliovision.sw.plots import fig5, track_figure

    labels = {"rotation": "accumulated rotation (deg)", "scale": "accumulated scale (product)",
              "translation": "accumulated x translation (px)"}
    fig5({n: (np.arange(1, r["pairs"] + 1), r["series"]["estimated"], r["series"]["true"], labels[n])
          for n, r in drift.items()}, os.path.join(folder, "fig5.png"))
    s = target["series"]
    track_figure(s["rows"], os.path.join(folder, "fig6.png"), dots=("red",),
                 truth={"red": s["true_red"]}, title="Fig. 6: red dot, observed (triangles) and Kalman estimates")


def report(result):
    """``report.md``: our accumulated errors next to the paper's."""
    lines = ["# heliovision demo: the paper's experiments", "",
             f"Ground: {result['ground']}; frames {result['frame_size'][0]}×{result['frame_size'][1]}, "
             f"sensor backend `{result['backend']}`; {result['frames']} frames in {result['seconds']} s.", "",
             table(result), "",
             "Accumulated error: |Σ estimated − Σ true| / Σ true over the sequence, the paper's measure "
             "(§VI.D); an invalid pair counts as no motion. Step error: Σ|estimated − true| / Σ true "
             "per pair, stricter. Re-entry: distance of the red dot's Kalman estimate from its true "
             "centre at the frame it is seen again (and the frame before, coasted with no measurement).",
             "", "![Fig. 5](fig5.png)", "", "![Fig. 6](fig6.png)", ""]
    return "\n".join(lines)


def table(result):
    rows = ["| test | true | estimated | accumulated error | step error | invalid pairs | paper |",
            "|---|---|---|---|---|---|---|"]
    for name, r in result["drift"].items():
        rows.append(f"| {name}, {r['pairs']} pairs: {r['measure']} | {r['true_total']:.4g} {r['unit']} | "
                    f"{r['estimated_total']:.4g} {r['unit']} | **{r['error_pct']:.3f} %** | "
                    f"{r['step_error_pct']:.3f} % | {r['invalid_pairs']} | {r['paper_error_pct']} % |")
    t = result["target"]
    if t.get("reentry_frame") is not None:
        rows.append(f"| target re-entry (red dot away {t['absent_frames']} frames) | | | "
                    f"**{t['reentry_error_px']:.2f} px** (coasted: {t['coasting_error_px']:.2f} px; "
                    f"max over 10 frames {t['reentry_error_10_frames_px']:.2f} px) | | | "
                    f"≈{t['paper_reentry_px']:.0f} px |")
    else:
        rows.append("| target re-entry | | | the run has no absence and re-entry of the red dot | | | ≈12 px |")
    return "\n".join(rows)


def text(result):
    return "\n".join([table(result), "",
                      f"wrote {os.path.join(result['out'], 'report.md')}, fig5.png, fig6.png, results.json "
                      f"({result['seconds']} s)"])
