#!/usr/bin/env python3
"""Peer benchmark (issue 13): a CathSim-style MuJoCo capsule-chain guidewire pushed and
rotated through an analytic S-bend tube, timed per control step of 1/7.5 s.

Settings and their sources are listed in benches/peers/README.md. In short:
- guidewire as CathSim (airvlab/cathsim, src/cathsim/dm/components/guidewire.py and
  config/guidewire.yaml): 80 capsule bodies, radius 0.5 mm, half-length 0.75 mm, 2 mm apart,
  two hinges (x, y) per body with stiffness 20 N·m/rad × 0.995^n and armature 0.05,
  density 672 kg/m³, condim 1 (frictionless contacts), a base body with a slide joint and
  a hinge (damping 2) driven by velocity actuators;
- options as CathSim's env.yaml: timestep 4 ms, implicitfast, Newton solver, sparse
  Jacobian, pyramidal cone, gravity 9.81 m/s² (here perpendicular to the S-bend's plane),
  medium density 1055 kg/m³ and viscosity 0.004 Pa·s;
- the tube wall as static box geoms tiling the wall (12 per ring, a ring every 2 mm of
  centerline), the convex pieces a convex decomposition of a tube would give (CathSim
  uses the convex hulls of its phantom's decomposition);
- a control step of 1/7.5 s is round(0.1333/0.004) = 33 physics steps (132 ms).

Units: MuJoCo runs in metres, kilograms and seconds (as CathSim); everything printed is
in mm, s and rad.

Usage:  python benches/peers/mujoco_wire.py [--episodes 1] [--steps 100] [--json]
"""

import argparse
import json
import math
import sys
import time

import mujoco
import numpy as np

# ---- scene: the S-bend (the same numbers as crates/physics/src/sbend.rs) -------------
LUMEN_RADIUS_MM = 2.0
BEND_RADIUS_MM = 40.0
BEND_ANGLE_RAD = math.pi / 4  # each arc: +45°, then −45°
LEAD_IN_MM = 20.0
LEAD_OUT_MM = 60.0

# ---- action profile (the same as `endonav bench sim --scene s-bend`) -----------------
CONTROL_DT_S = 1.0 / 7.5
PUSH_MM_S = 10.0
ROTATE_RAD_S = math.pi / 2
ROTATE_HALF_PERIOD_STEPS = 8


def action(k):
    """Base translation speed (mm/s) and rotation speed (rad/s) of control step k."""
    sign = 1.0 if (k // ROTATE_HALF_PERIOD_STEPS) % 2 == 0 else -1.0
    return PUSH_MM_S, sign * ROTATE_RAD_S


# ---- guidewire: CathSim's numbers --------------------------------------------------
N_BODIES = 80
SPHERE_RADIUS_M = 0.0005  # CathSim: diameter 1 mm
CYL_HALF_M = SPHERE_RADIUS_M * 1.5
OFFSET_M = SPHERE_RADIUS_M + CYL_HALF_M * 2  # 2 mm between bodies
STIFFNESS = 20.0  # N·m/rad, × 0.995 per body (CathSim)
ARMATURE = 0.05
DENSITY = 672.0
TIMESTEP_S = 0.004
WALL_THICKNESS_MM = 4.0
WALL_SOLREF = "0.008 1"
WIRE_LENGTH_M = N_BODIES * OFFSET_M


def centerline(spacing_mm, behind_mm):
    """Points (mm) and unit tangents of the S-bend centerline in the x–z plane, from
    `behind_mm` behind the insertion point (origin, heading +z) to the end of the lead-out,
    with the first arc turning toward +x."""
    pts, tans = [], []

    def add_straight(p0, d, length):
        n = max(1, int(math.ceil(length / spacing_mm)))
        for i in range(n):
            pts.append(p0 + d * (length * i / n))
            tans.append(d.copy())
        return p0 + d * length

    def add_arc(p0, d, toward, angle):
        center = p0 + toward * BEND_RADIUS_MM
        e0 = -toward
        length = BEND_RADIUS_MM * angle
        n = max(1, int(math.ceil(length / spacing_mm)))
        for i in range(n):
            a = angle * i / n
            pts.append(center + (e0 * math.cos(a) + d * math.sin(a)) * BEND_RADIUS_MM)
            tans.append(-e0 * math.sin(a) + d * math.cos(a))
        end = center + (e0 * math.cos(angle) + d * math.sin(angle)) * BEND_RADIUS_MM
        end_dir = -e0 * math.sin(angle) + d * math.cos(angle)
        return end, end_dir

    z = np.array([0.0, 0.0, 1.0])
    x = np.array([1.0, 0.0, 0.0])
    p = add_straight(-z * behind_mm, z, behind_mm + LEAD_IN_MM)
    p, d = add_arc(p, z, x, BEND_ANGLE_RAD)
    toward = -(x - d * x.dot(d))
    toward /= np.linalg.norm(toward)
    p, d = add_arc(p, d, toward, BEND_ANGLE_RAD)
    p = add_straight(p, d, LEAD_OUT_MM)
    pts.append(p)
    tans.append(d)
    return np.array(pts), np.array(tans)


def tube_geoms_xml(behind_mm, ring_mm=2.0, sectors=12, thickness_mm=WALL_THICKNESS_MM):
    """The tube wall as static boxes: one ring of `sectors` boxes every `ring_mm`."""
    pts, tans = centerline(ring_mm, behind_mm)
    out = []
    up = np.array([0.0, 1.0, 0.0])  # ⊥ the bend plane
    r_mid = LUMEN_RADIUS_MM + 0.5 * thickness_mm
    half_w = (LUMEN_RADIUS_MM + thickness_mm) * math.tan(math.pi / sectors) * 1.05
    for i in range(len(pts) - 1):
        c = 0.5 * (pts[i] + pts[i + 1])
        t = pts[i + 1] - pts[i]
        seg = np.linalg.norm(t)
        t /= seg
        n1 = np.cross(up, t)
        n1 /= np.linalg.norm(n1)
        n2 = np.cross(t, n1)
        # boxes overlap along the axis so that the outer side of a bend has no gaps
        half_l = 0.5 * seg * (1.0 + (LUMEN_RADIUS_MM + thickness_mm) / BEND_RADIUS_MM) + 0.05
        for s in range(sectors):
            phi = 2 * math.pi * s / sectors
            radial = n1 * math.cos(phi) + n2 * math.sin(phi)
            tang = np.cross(t, radial)
            pos = (c + radial * r_mid) * 1e-3
            # box axes: x radial, y tangential, z along the tube
            xa, ya = radial, tang
            out.append(
                '<geom type="box" solref="%s" size="%.6g %.6g %.6g" pos="%.6g %.6g %.6g" '
                'xyaxes="%.6g %.6g %.6g %.6g %.6g %.6g"/>'
                % (
                    WALL_SOLREF,
                    0.5 * thickness_mm * 1e-3, half_w * 1e-3, half_l * 1e-3,
                    pos[0], pos[1], pos[2],
                    xa[0], xa[1], xa[2], ya[0], ya[1], ya[2],
                )
            )
    return "\n".join(out)


def wire_xml():
    """CathSim's guidewire chain, its base WIRE_LENGTH behind the insertion point so that
    the tip starts at the insertion point (origin), heading +z."""
    body = []
    stiff = STIFFNESS
    close = []
    body.append(
        '<body name="b0" pos="0 0 %.6g">' % (-WIRE_LENGTH_M)
        + '<geom name="g0"/>'
        + '<joint name="slider" type="slide" axis="0 0 1" range="0 0.2" stiffness="0" damping="2"/>'
        + '<joint name="rotator" type="hinge" axis="0 0 1" stiffness="0" damping="2"/>'
    )
    close.append("</body>")
    for n in range(1, N_BODIES):
        body.append(
            '<body name="b%d" pos="0 0 %.6g"><geom name="g%d"/>' % (n, OFFSET_M, n)
            + '<joint name="j0_%d" axis="1 0 0" stiffness="%.6g"/>' % (n, stiff)
            + '<joint name="j1_%d" axis="0 1 0" stiffness="%.6g"/>' % (n, stiff)
        )
        stiff *= 0.995
        close.append("</body>")
    body.append('<site name="tip" pos="0 0 %.6g" size="0.0005"/>' % OFFSET_M)
    return "".join(body) + "".join(close)


def model_xml(kv_slide, kv_rot, fluid=False):
    behind_mm = WIRE_LENGTH_M * 1e3 + 20.0
    medium = 'density="1055" viscosity="0.004"' if fluid else ""
    return f"""
<mujoco model="sbend_peer">
  <compiler autolimits="true" angle="radian"/>
  <option timestep="{TIMESTEP_S}" gravity="0 -9.81 0" {medium}
          integrator="implicitfast" cone="pyramidal" jacobian="sparse" solver="Newton"/>
  <default>
    <geom type="capsule" size="{SPHERE_RADIUS_M} {CYL_HALF_M}" density="{DENSITY}" condim="1"
          friction="0.1"/>
    <joint type="hinge" pos="0 0 {-OFFSET_M / 2}" armature="{ARMATURE}" stiffness="{STIFFNESS}"/>
  </default>
  <worldbody>
    <body name="tube">
{tube_geoms_xml(behind_mm)}
    </body>
    {wire_xml()}
  </worldbody>
  <actuator>
    <velocity joint="slider" kv="{kv_slide}" ctrlrange="-1 1" forcerange="-300 300"/>
    <velocity joint="rotator" kv="{kv_rot}" ctrlrange="-10 10" forcerange="-300 300"/>
  </actuator>
</mujoco>
"""


def progress_mm(tip_mm, pts, arc):
    """Arc length (mm) along the centerline of the closest centerline sample to the tip,
    measured from the insertion point; and the tip's distance from the centerline (mm)."""
    d = np.linalg.norm(pts - tip_mm, axis=1)
    i = int(np.argmin(d))
    return arc[i], d[i]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=1, help="timed episodes")
    ap.add_argument("--steps", type=int, default=100, help="control steps per episode")
    ap.add_argument("--kv-slide", type=float, default=2000.0,
                    help="slide velocity-servo gain, N·s/m (CathSim: 5, which stalls at "
                         "0.05 N at 10 mm/s; see README)")
    ap.add_argument("--kv-rot", type=float, default=5.0,
                    help="rotation velocity-servo gain, N·m·s/rad (CathSim's kv)")
    ap.add_argument("--fluid", action="store_true",
                    help="CathSim's medium (density 1055 kg/m³, viscosity 0.004 Pa·s): "
                         "about 10× slower per step with implicitfast")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--verbose", action="store_true", help="print progress per control step")
    args = ap.parse_args()
    if args.episodes < 1 or args.steps < 1:
        sys.exit("--episodes and --steps must be >= 1")

    model = mujoco.MjModel.from_xml_string(model_xml(args.kv_slide, args.kv_rot, args.fluid))
    data = mujoco.MjData(model)
    substeps = int(round(CONTROL_DT_S / model.opt.timestep))
    tip_site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tip")
    slider = model.joint("slider").qposadr[0]
    rotator = model.joint("rotator").qposadr[0]
    pts, _ = centerline(0.25, 0.0)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])

    wall_s = 0.0
    cpu_s = 0.0
    contacts = 0
    per_step = []
    for ep in range(args.episodes):
        mujoco.mj_resetData(model, data)
        mujoco.mj_forward(model, data)
        for k in range(args.steps):
            v_mm_s, w_rad_s = action(k)
            data.ctrl[0] = v_mm_s * 1e-3
            data.ctrl[1] = w_rad_s
            t0, c0 = time.perf_counter(), time.thread_time()
            ncon = 0
            for _ in range(substeps):
                mujoco.mj_step(model, data)
                ncon += data.ncon
            wall_s += time.perf_counter() - t0
            cpu_s += time.thread_time() - c0
            contacts += ncon
            if ep == 0:
                tip = data.site_xpos[tip_site] * 1e3
                s, off = progress_mm(tip, pts, arc)
                per_step.append({
                    "step": k,
                    "base_inserted_mm": data.qpos[slider] * 1e3,
                    "base_rotation_rad": data.qpos[rotator],
                    "tip_progress_mm": s,
                    "tip_off_centerline_mm": off,
                    "contacts_per_physics_step": ncon / substeps,
                })
                if args.verbose:
                    print(json.dumps(per_step[-1]))
    steps = args.episodes * args.steps
    last = per_step[-1]
    arc1_end = LEAD_IN_MM + BEND_RADIUS_MM * BEND_ANGLE_RAD
    arc2_end = arc1_end + BEND_RADIUS_MM * BEND_ANGLE_RAD
    report = {
        "simulator": "mujoco",
        "mujoco_version": mujoco.__version__,
        "bodies": N_BODIES,
        "timestep_s": model.opt.timestep,
        "physics_steps_per_control_step": substeps,
        "wall_geoms": int(model.ngeom - N_BODIES),
        "fluid": args.fluid,
        "kv_slide": args.kv_slide,
        "kv_rot": args.kv_rot,
        "control_steps": steps,
        "wall_s": wall_s,
        "thread_cpu_s": cpu_s,
        "control_steps_per_second": steps / wall_s,
        "control_steps_per_cpu_second": steps / cpu_s,
        "mean_contacts_per_physics_step": contacts / (steps * substeps),
        "final_base_inserted_mm": last["base_inserted_mm"],
        "final_tip_progress_mm": last["tip_progress_mm"],
        "final_tip_off_centerline_mm": last["tip_off_centerline_mm"],
        # the lumen radius is 2 mm; MuJoCo's soft contacts let a capsule (radius 0.5 mm)
        # sink up to about 1 mm into the wall here, so > 3.5 mm means it left the tube
        "max_tip_off_centerline_mm": max(p["tip_off_centerline_mm"] for p in per_step),
        "tip_passed_both_arcs": bool(max(p["tip_progress_mm"] for p in per_step) > arc2_end),
        "tip_progress_mm_every_10_steps": [round(p["tip_progress_mm"], 1) for p in per_step[::10]],
    }
    if args.json:
        print(json.dumps(report))
    else:
        print(f"MuJoCo {mujoco.__version__}: {N_BODIES}-body capsule chain in the S-bend, "
              f"{substeps} × {model.opt.timestep * 1e3:.0f} ms per control step")
        print(f"  {report['control_steps_per_second']:.1f} control steps/s wall, "
              f"{report['control_steps_per_cpu_second']:.1f} per CPU second")
        print(f"  base inserted {last['base_inserted_mm']:.1f} mm, tip at "
              f"{last['tip_progress_mm']:.1f} mm along the centerline "
              f"(arcs end at {arc1_end:.1f} and {arc2_end:.1f} mm), "
              f"{report['mean_contacts_per_physics_step']:.1f} contacts per physics step")


if __name__ == "__main__":
    main()
