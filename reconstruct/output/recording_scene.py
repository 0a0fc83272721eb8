"""The rerun recording of a scene with several bullet paths (reconstruct.inverse.origins.SceneResult): each path's
evidence, candidates, shooter cloud, best trajectory and regions in its own colour (the figures' colours), the joint
regions of the best grouping, the verdict and the hypotheses, the ground and the obstacles as in the one-path
recording (recording_case).

Entity paths (scene frame ENU, metres, z up):
  scene/paths/<id>/evidence/<item>            the path's items (labelled; perforations / ricochets with their role)
  scene/paths/<id>/evidence/<item>/direction  measured direction (arrow)
  scene/paths/<id>/candidates/cNNN            candidate trajectories, in the path's colour
  scene/paths/<id>/cloud                      muzzle positions (weighted draws of the accepted solutions)
  scene/paths/<id>/best, scene/paths/<id>/best_path   the path's best estimate and its trajectory
  scene/paths/<id>/region_95, region_50       the path's plan-view HPD polygons (at its estimate's height)
  scene/joint/<id1>-and-<id2>/region_95, region_50, position   each joint region of the best grouping (white)
  scene/ground, scene/obstacles/<id>          as in recording_case
  scene/origin                                the verdict, the hypotheses table and the joint regions (Markdown)
  report (Markdown), provenance (JSON text)
"""

from __future__ import annotations

import json

import numpy as np

from reconstruct.inverse import outline, trace
from reconstruct.output.figures import path_colours
from reconstruct.output.recording import recording_for
from reconstruct.output.scene_report import hypotheses_table, joint_region_lines
from reconstruct.output.recording_case import _ground_extent, _log_obstacles, evidence_label, log_ground

JOINT_RGBA = [255, 255, 255, 255]


def _rgba(hex_colour: str, alpha: int = 255) -> list[int]:
    return [int(hex_colour[k:k + 2], 16) for k in (1, 3, 5)] + [alpha]


def joint_entity(paths) -> str:
    """The entity path of a joint region of the paths ``paths``."""
    return "scene/joint/" + "-and-".join(paths)


def origin_text(summary: dict) -> str:
    """The verdict, the groupings with their Bayes factors and probabilities (and how they move with the prior's
    area), and the joint regions, as Markdown: what the origin panel shows."""
    o = summary.get("origin") or {}
    L = [f"**verdict**: {o.get('verdict', '')}", ""]
    if o.get("hypotheses"):
        L += hypotheses_table(o) + [""]
    for line in joint_region_lines(o):
        L += [line, ""]
    if o.get("prior"):
        L.append(f"**prior**: {o['prior']['meaning']}; {o['prior']['groupings_prior']}")
    return "\n".join(L)


def _blueprint():
    import rerun.blueprint as rrb  # deferred: heavy (rerun), loaded by recording_for anyway
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Spatial3DView(name="scene (ENU, m)", origin="scene"),
                       rrb.TextDocumentView(name="origin of the shots", origin="scene/origin"),
                       column_shares=[3, 2]),
        collapse_panels=True)


def _strips(region, u) -> list[np.ndarray]:
    out = []
    for part in (region or {}).get("parts", []):
        xy = outline(part)
        out.append(np.hstack([xy, np.full((xy.shape[0], 1), u)]))
    return out


def write_scene_recording(path, scene, report_text: str | None = None, provenance: dict | None = None,
                          n_candidates: int = 60, n_cloud: int = 2000, seed: int = 0, *, atomic: bool = True) -> None:
    ids = [ps["path"] for ps in scene.summary["paths"]]
    colours = {k: _rgba(v) for k, v in path_colours(ids).items()}
    rng = np.random.default_rng(seed)
    with recording_for(path, atomic) as (rr, rec):
        rec.send_blueprint(_blueprint())
        rec.log("scene", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        case = scene.case
        log_ground(rr, rec, case.constraints, [p for res in scene.paths for p in _ground_extent(res)])
        _log_obstacles(rr, rec, case.obstacles)
        u_of = {}
        for pid, res in zip(ids, scene.paths, strict=True):
            base, c = f"scene/paths/{pid}", colours[pid]
            sh = res.summary.get("shooter") if res.status == "ok" else None
            scale = max(1.0, 0.1 * (sh["range_m"] if sh else 10.0))
            for e in res.case.evidence:
                rec.log(f"{base}/evidence/{e.id}", rr.Points3D([e.position], labels=[evidence_label(e)], colors=[c],
                                                               radii=[max(0.02, float(np.max(e.position_sigma)))]),
                        static=True)
                d = e.nominal_direction()
                if d is not None:
                    rec.log(f"{base}/evidence/{e.id}/direction",
                            rr.Arrows3D(origins=[e.position - scale * d], vectors=[scale * d], colors=[c]), static=True)
            if sh is None:
                continue
            sol = res.solutions
            w = sol["weight"]
            acc = np.nonzero(w > 0)[0]
            p = w[acc] / w[acc].sum()
            cloud = acc if acc.size <= n_cloud else rng.choice(acc, n_cloud, replace=False, p=p)
            rec.log(f"{base}/cloud", rr.Points3D(np.stack([sol["e_m"][cloud], sol["n_m"][cloud], sol["u_m"][cloud]], 1),
                                                 colors=[c[:3] + [120]], radii=0.02 * scale / 10 + 0.01), static=True)
            rec.log(f"{base}/best", rr.Points3D([sh["position_m"]], radii=[0.05 + 0.02 * scale], labels=[pid],
                                                colors=[c]), static=True)
            u = float(np.average(sol["u_m"][acc], weights=w[acc]))
            u_of[pid] = u
            for key, region in (("region_95", sh["region"]), ("region_50", sh["region_50"])):
                rec.log(f"{base}/{key}", rr.LineStrips3D(_strips(region, u), colors=[c]), static=True)
            cand = acc if acc.size <= n_candidates else rng.choice(acc, n_candidates, replace=False, p=p)
            strips = [q["pos"] for q in trace(res, cand)]
            for k, q in enumerate(strips):
                rec.log(f"{base}/candidates/c{k:03d}", rr.LineStrips3D([q], colors=[c[:3] + [110]]), static=True)
            best = trace(res, [res.best_index], n_points=200)[0]
            rec.log(f"{base}/best_path", rr.LineStrips3D([best["pos"]], colors=[c], radii=[0.02]), static=True)
        for jr in (scene.summary.get("origin") or {}).get("joint_regions", []):
            base = joint_entity(jr["paths"])
            u = float(np.mean([u_of[q] for q in jr["paths"] if q in u_of])) if u_of else 0.0
            for key, region in (("region_95", jr["region"]), ("region_50", jr["region_50"])):
                rec.log(f"{base}/{key}", rr.LineStrips3D(_strips(region, u), colors=[JOINT_RGBA],
                                                         radii=[0.04 if key == "region_95" else 0.02]), static=True)
            pos = list(jr["position_m"][:2]) + [u]
            rec.log(f"{base}/position", rr.Points3D([pos], labels=["joint: " + " + ".join(jr["paths"])],
                                                    colors=[JOINT_RGBA], radii=[0.08]), static=True)
        rec.log("scene/origin", rr.TextDocument(origin_text(scene.summary), media_type=rr.MediaType.MARKDOWN),
                static=True)
        if report_text:
            rec.log("report", rr.TextDocument(report_text, media_type=rr.MediaType.MARKDOWN), static=True)
        if provenance:
            rec.log("provenance", rr.TextDocument(json.dumps(provenance, indent=2)), static=True)
