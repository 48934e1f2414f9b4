"""``uav-bench ela``: landscape features of the UAV suite versus BBOB and CEC 2022."""

from __future__ import annotations

import argparse
import collections
import json
import os
from pathlib import Path

from uavcore.cli._common import flag


def _ints(text: str) -> list[int]:
    from uavcore.ela.problems import parse_selection

    return parse_selection(text)


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from uavcore.cli._common import command

    p = command(sub, example="uav-bench ela -n 10 -i 0-55 -j 2 -o out/ela",
        name=
        "ela", help="ELA features of the UAV instances vs BBOB/CEC2022, PCA/t-SNE/UMAP figure",
        description="Compute the six classical ELA feature sets (ela_distr, ela_meta, disp, nbc, pca, ic) with "
                    "samples_per_dim x dim uniform samples and min-max normalised objective values for the UAV "
                    "instances at --waypoints (dim 3n), BBOB f1-f24 (ioh) and CEC2022 F1-F12 (ioh; dims 2/10/20 "
                    "only); then select features, standardise and embed them all together. Features are "
                    "cached per problem (cache key: problem, dim, samples, seed, settings, feature version).")
    flag(p, "--waypoints", type=int, default=10, help="UAV waypoints (dim = 3n; default 10 -> 30)")
    flag(p, "--instances", default="0-55", help="UAV instance indices, e.g. 0-55 or 0,7,12-15")
    flag(p, "--bbob-dims", default="30,20", help="BBOB dimensions ('' for none; default 30,20)")
    flag(p, "--bbob-instances", default="1-3", help="BBOB instance ids (default 1-3)")
    flag(p, "--bbob-functions", default="1-24", help="BBOB function ids (default 1-24)")
    flag(p, "--cec-dims", default="20", help="CEC2022 dimensions, from 2,10,20 ('' for none; default 20)")
    flag(p, "--samples-per-dim", type=int, default=250, help="sample size per dimension (default 250)")
    flag(p, "--seed", type=int, default=2501, help="sample-design and IC-tour seed (default 2501)")
    flag(p, "--x-scaling", choices=("unit", "box"), default="unit",
         help="features on the sample in [0,1]^d (default) or in each problem's own box")
    flag(p, "--adj-r2", choices=("flacco", "pflacco"), default="flacco",
         help="ela_meta adjusted-R2 formula (default: R flacco's)")
    flag(p, "--max-corr", type=float, default=0.95, help="drop one of two features with |r| above this")
    flag(p, "--embeddings", default="pca,tsne,umap",
         help="comma list of pca, tsne (scikit-learn), umap (umap-learn); missing packages are skipped")
    flag(p, "--workers", type=int, default=min(2, os.cpu_count() or 1), help="processes")
    flag(p, "--cache-dir", default=None, help="feature cache root (default ~/.cache/uavcore/ela)")
    flag(p, "--no-cache", action="store_true", help="neither read nor write the feature cache")
    flag(p, "--out", default="out/ela", help="output folder (CSV, JSON summary, figure)")
    flag(p, "--figure", default=None, help="figure path (default OUT/ela_embedding.png)")
    flag(p, "--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from uavcore.ela import problems as P
    from uavcore.ela import study as S
    from uavcore.errors import InvalidOptionError

    if args.waypoints < 1:
        msg = f"--waypoints must be >= 1, got {args.waypoints}"
        raise InvalidOptionError(msg)
    cfg = S.ELAConfig(samples_per_dim=args.samples_per_dim, seed=args.seed, x_scaling=args.x_scaling,
                      adj_r2=args.adj_r2)
    from uavcore.cli._common import instance_selector

    try:
        sel = list(instance_selector(args.instances))
    except argparse.ArgumentTypeError as exc:
        raise InvalidOptionError(f"--instances: {exc}") from None
    refs = P.uav_refs(args.waypoints, sel)
    for d in _ints(args.bbob_dims):
        refs += P.bbob_refs(d, tuple(_ints(args.bbob_instances)), tuple(_ints(args.bbob_functions)))
    for d in _ints(args.cec_dims):
        refs += P.cec2022_refs(d)
    if len(refs) < 3:
        msg = "select at least 3 problems in total"
        raise InvalidOptionError(msg)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = S.compute_all(refs, cfg, workers=args.workers, cache=args.cache_dir, use_cache=not args.no_cache,
                         progress=not args.no_progress)
    M, names = S.feature_matrix(rows)
    kept, dropped = S.select_features(M, names, max_corr=args.max_corr)
    Z = S.standardise(M[:, kept])
    methods = [m.strip() for m in args.embeddings.split(",") if m.strip()]
    emb = S.embed(Z, methods=methods, seed=args.seed)
    S.write_features_csv(rows, out / "features.csv")
    with open(out / "embedding.csv", "w") as fh:
        fh.write("key,group," + ",".join(f"{m}_1,{m}_2" for m in emb) + "\n")
        for i, r in enumerate(rows):
            vals = ",".join(f"{emb[m][0][i, 0]:.6g},{emb[m][0][i, 1]:.6g}" for m in emb)
            fh.write(f"{r.ref.key},{S.group_of(r.ref)},{vals}\n")
    near = S.nearest_reference(rows, Z)
    with open(out / "nearest.csv", "w") as fh:
        fh.write("uav,nearest,distance\n")
        for a, b, d in near:
            fh.write(f"{a.ref.key},{b.ref.key},{d:.4f}\n")
    fig = Path(args.figure) if args.figure else out / "ela_embedding.png"
    n_uav = sum(r.ref.suite == "uav" for r in rows)
    S.plot_embeddings(rows, emb, fig, title=f"ELA feature space: {len(rows)} problems, {len(kept)} of {len(names)} "
                                            f"features, {cfg.samples_per_dim}*dim samples (seed {cfg.seed})")
    counts = collections.Counter(S.group_of(r.ref) for r in rows)
    nearest_counts = collections.Counter(f"{b.ref.suite}:f{b.ref.fid}" for _, b, _ in near)
    summary = {
        "config": {**cfg.__dict__, "sets": list(cfg.sets), "tag": cfg.tag, "waypoints": args.waypoints},
        "problems": dict(counts), "features_total": len(names), "features_kept": [names[j] for j in kept],
        "features_dropped": dropped, "embeddings": {m: note for m, (_, note) in emb.items()},
        "seconds_per_problem": {g: float(np.mean([r.seconds for r in rows if S.group_of(r.ref) == g])) for g in counts},
        "uav_nearest_reference": dict(nearest_counts.most_common()),
        "figure": str(fig),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(f"{len(rows)} problems ({', '.join(f'{g}: {c}' for g, c in counts.items())}); "
          f"{len(kept)} of {len(names)} features kept")
    for n, why in dropped.items():
        print(f"  dropped {n}: {why}")
    if near:
        print(f"nearest reference problem of the {n_uav} UAV instances: "
              + ", ".join(f"{k} x{v}" for k, v in nearest_counts.most_common()))
    print(f"wrote {out}/features.csv, embedding.csv, nearest.csv, summary.json and {fig}")
    return 0
