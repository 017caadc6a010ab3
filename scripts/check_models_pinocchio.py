#!/usr/bin/env python3
"""Imports every robot of example-robot-data whose SRDF names end effectors with
`legfeas model import` (no hand edits) and compares its kinematics with Pinocchio's.

For each robot, at the SRDF's default pose and at random configurations within the joint
limits: the mass, the whole-body CoM, each foot's position, each limb's Jacobian and its
gravity torques, from `legfeas eval` (kind "kinematics") against Pinocchio's own URDF parser
(`buildModelFromUrdf`, fixed base, the trunk at the identity) — all within --tol (1e-9).
Then `legfeas model show` gives the standing feasible region of each, and an import without
the SRDF (limbs detected) is compared with the SRDF import for the quadrupeds.

    pip install pin example-robot-data
    python3 scripts/check_models_pinocchio.py --legfeas target/release/legfeas

Exit status 1 when any comparison fails; the table it prints is the report.
"""

import argparse
import glob
import json
import os
import subprocess
import sys
import tempfile
import tomllib

import numpy as np
import pinocchio as pin


def robots_dir():
    import site

    for base in site.getsitepackages() + [site.getusersitepackages()]:
        d = os.path.join(base, "cmeel.prefix", "share", "example-robot-data", "robots")
        if os.path.isdir(d):
            return d
    sys.exit("example-robot-data is not installed: pip install example-robot-data")


def robots(root):
    """(name, urdf, srdf) of every SRDF with end effectors, its URDF of the same stem (the
    robots whose URDF has another name are listed by hand)."""
    by_hand = {
        "hyq": "hyq_description/robots/hyq_no_sensors.urdf",
        "talos": "talos_data/robots/talos_reduced.urdf",
        "alexander": "alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf",
        "solo12": "solo_description/robots/solo12.urdf",
    }
    out = []
    for srdf in sorted(glob.glob(os.path.join(root, "*", "srdf", "*.srdf"))):
        text = open(srdf, encoding="utf-8").read()
        if "<end_effector" not in strip_comments(text):
            continue
        stem = os.path.splitext(os.path.basename(srdf))[0]
        pkg = os.path.dirname(os.path.dirname(srdf))
        urdf = None
        for sub in ("urdf", "robots"):
            p = os.path.join(pkg, sub, stem + ".urdf")
            if os.path.isfile(p):
                urdf = p
        if stem in by_hand:
            urdf = os.path.join(root, by_hand[stem])
        if urdf is None:
            print(f"  skip {stem}: no URDF named {stem}.urdf", file=sys.stderr)
            continue
        name = stem.replace("-", "_")
        if name == "anymal":  # ANYmal B and C share the stem
            name = os.path.basename(pkg).split("_simple")[0]
        out.append((name, urdf, srdf))
        if stem == "solo":  # solo.srdf is shared by solo8 (solo.urdf) and solo12
            out.append(("solo12", os.path.join(root, by_hand["solo12"]), srdf))
    return out


def strip_comments(text):
    out, i = [], 0
    while True:
        j = text.find("<!--", i)
        if j < 0:
            out.append(text[i:])
            return "".join(out)
        out.append(text[i:j])
        k = text.find("-->", j)
        i = len(text) if k < 0 else k + 3


def run(cmd):
    return subprocess.run(cmd, capture_output=True, text=True)


def pin_q(model, values):
    """Pinocchio's q from joint name → value (continuous joints as cos, sin)."""
    q = pin.neutral(model)
    for j in range(1, model.njoints):
        name = model.names[j]
        if name in values:
            v, iq, nq = values[name], model.joints[j].idx_q, model.joints[j].nq
            if nq == 1:
                q[iq] = v
            else:
                q[iq], q[iq + 1] = np.cos(v), np.sin(v)
    return q


def compare(exe, name, urdf, folder, side, values, tol, load=None):
    """The largest differences between legfeas and Pinocchio at one configuration; `load`
    builds Pinocchio's model (default: its URDF parser with a free-flyer root)."""
    limbs = side["limb"]
    prob = {
        "kind": "kinematics",
        "model": os.path.join(folder, side.get("_file", "model.toml")),
        "joint_positions": {j: values[j] for l in limbs for j in l["joints"]},
    }
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(prob, f)
    r = run([exe, "eval", f.name])
    os.unlink(f.name)
    if r.returncode != 0:
        return None, r.stderr.strip()
    ours = json.loads(r.stdout)
    # A free-flyer root at the identity: the root link's mass counts (a fixed base would
    # leave it in the universe).
    model = load() if load else pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    data = model.createData()
    allv = dict(side.get("frozen", {}))
    allv.update(values)
    q = pin_q(model, allv)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    trunk = data.oMf[model.getFrameId(side["trunk"])]
    R, t = trunk.rotation, trunk.translation
    model.gravity.linear = R @ np.array([0.0, 0.0, -9.81])
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    pin.computeJointJacobians(model, data, q)
    g = pin.computeGeneralizedGravity(model, data, q)
    com = R.T @ (pin.centerOfMass(model, data, q) - t)
    d = {
        "mass": abs(pin.computeTotalMass(model) - ours["mass"]),
        "com": np.abs(com - np.array(ours["com"])).max(),
        "foot": 0.0,
        "jacobian": 0.0,
        "gravity": 0.0,
    }
    for l in limbs:
        o = ours["limbs"][l["name"]]
        fid = model.getFrameId(l["foot"])
        foot = R.T @ (data.oMf[fid].translation - t)
        d["foot"] = max(d["foot"], np.abs(foot - np.array(o["foot_position"])).max())
        J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        cols = [model.joints[model.getJointId(j)].idx_v for j in l["joints"]]
        Jt = R.T @ J[:3, cols]
        d["jacobian"] = max(d["jacobian"], np.abs(Jt - np.array(o["jacobian"])).max())
        d["gravity"] = max(
            d["gravity"], np.abs(g[cols] - np.array(o["gravity_torque"])).max()
        )
    return d, None


def worst_over(args, name, urdf, folder, side, configs, failures, load=None):
    """The largest difference of each quantity over the configurations; failures noted."""
    worst = {}
    for values in configs:
        d, e = compare(args.legfeas, name, urdf, folder, side, values, args.tol, load)
        if e:
            failures.append(f"{name}: eval failed: {e}")
            break
        for k, v in d.items():
            worst[k] = max(worst.get(k, 0.0), v)
    bad = [k for k, v in worst.items() if v > args.tol]
    if bad:
        failures.append(f"{name}: {', '.join(f'{k} {worst[k]:.2e}' for k in bad)} above {args.tol:g}")
    return worst


MJCF = {
    # file: foot point in the foot body (from the file, as shared/models/mjcf/NOTICE.md reads
    # it) per limb name, and the torque limit of each joint class (N·m)
    "go2_mjcf/go2.xml": (
        {l: (-0.002, 0.0, -0.213) for l in ["lf", "rf", "lh", "rh"]},
        {"hip": 23.7, "thigh": 23.7, "calf": 45.43},
    ),
    "anymal_c_mjcf/anymal_c.xml": (
        {"lf": (0.01305, -0.08795, -0.31547), "rh": (0.01305, -0.08795, -0.31547),
         "rf": (0.01305, 0.08795, -0.31547), "lh": (0.01305, 0.08795, -0.31547)},
        {"haa": 80.0, "hfe": 80.0, "kfe": 80.0},
    ),
    "h1/h1.xml": (
        # the mean of the middles of the three sole capsules (foot1, foot2, foot3)
        {l: ((-0.035 + 0.02) / 6 + (0.02 + 0.115) / 6 + 0.14 / 3, 0.0,
             (-0.056 - 0.045) / 6 + (-0.045 - 0.056) / 6 - 0.056 / 3)
         for l in ["left_ankle_link_foot", "right_ankle_link_foot"]},
        {"hip_yaw": 200, "hip_roll": 200, "hip_pitch": 200, "knee": 300, "ankle": 40,
         "shoulder_pitch": 40, "shoulder_roll": 40, "shoulder_yaw": 18, "elbow": 18},
    ),
}


def check_mjcf(args, rng, out, failures):
    """The shipped MJCF files (MuJoCo Menagerie's Go2, ANYmal C and H1, in models/) against
    Pinocchio's MJCF parser (kinematics at each limb's foot body), the foot points and torque
    limits against the file, and Go2's MJCF against Go2's URDF."""
    base = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "models")
    rows = []
    for rel, (feet, limits) in MJCF.items():
        xml = os.path.join(base, rel)
        name = "mjcf_" + os.path.splitext(os.path.basename(rel))[0]
        if args.only and args.only not in name:
            continue
        r = run([args.legfeas, "model", "import", xml, "--name", name, "--out", out])
        if r.returncode != 0:
            failures.append(f"{name}: import failed: {r.stderr.strip()}")
            continue
        folder = os.path.join(out, name)
        side = tomllib.load(open(os.path.join(folder, "model.toml"), "rb"))
        # Pinocchio has frames at bodies: compare at each foot body (the foot link's parent).
        check = dict(side)
        check["limb"] = [dict(l, foot=l["foot"].removesuffix("_foot")) for l in side["limb"]]
        check["_file"] = "check.toml"
        text = open(os.path.join(folder, "model.toml")).read()
        for l in side["limb"]:
            text = text.replace(f'foot = "{l["foot"]}"', f'foot = "{l["foot"].removesuffix("_foot")}"')
        open(os.path.join(folder, "check.toml"), "w").write(text)
        model = pin.buildModelFromMJCF(xml)
        limits_q = {}
        for j in range(1, model.njoints):
            iq, nq = model.joints[j].idx_q, model.joints[j].nq
            if nq == 1:
                limits_q[model.names[j]] = (max(model.lowerPositionLimit[iq], -np.pi), min(model.upperPositionLimit[iq], np.pi))
        configs = [{j: v for l in side["limb"] for j, v in zip(l["joints"], l["default"])}]
        for _ in range(args.configs):
            configs.append({j: float(rng.uniform(*limits_q[j])) for l in side["limb"] for j in l["joints"]})
        worst = worst_over(args, name, None, folder, check, configs, failures, lambda: pin.buildModelFromMJCF(xml))
        # Foot points and torque limits, from the file.
        prob = {"kind": "kinematics", "model": os.path.join(folder, "model.toml"), "joint_positions": {}}
        chk = {"kind": "kinematics", "model": os.path.join(folder, "check.toml"), "joint_positions": {}}
        res = []
        for p in (prob, chk):
            with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
                json.dump(p, f)
            res.append(json.loads(run([args.legfeas, "eval", f.name]).stdout))
            os.unlink(f.name)
        data = model.createData()
        q = pin_q(model, configs[0])
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        foot_err, lim_err = 0.0, 0.0
        for l in (l for l in side["limb"] if l["name"] in feet):
            body = data.oMf[model.getFrameId(l["foot"].removesuffix("_foot"))]
            root = data.oMf[model.getFrameId(side["trunk"])]
            want = root.rotation.T @ (body.rotation @ np.array(feet[l["name"]]) + body.translation - root.translation)
            foot_err = max(foot_err, np.abs(want - np.array(res[0]["limbs"][l["name"]]["foot_position"])).max())
        for cls, js in side.get("joint_classes", {}).items():
            for j in js:
                for l in res[0]["limbs"].values():
                    if j in l["joints"]:
                        k = l["joints"].index(j)
                        lim_err = max(lim_err, abs(l["torque_max"][k] - limits[cls]))
        if foot_err > 1e-9 or lim_err > 1e-9:
            failures.append(f"{name}: foot points off by {foot_err:.2e} m, torque limits by {lim_err:.2e} N·m")
        show = run([args.legfeas, "model", "show", folder])
        standing = next((l.strip() for l in show.stdout.splitlines() if l.strip().startswith("standing")), show.stderr.strip())
        rows.append((name, f"{len(side['limb'])} limbs", f"{max(worst.values()) if worst else float('nan'):.1e}", f"feet {foot_err:.0e}, τ {lim_err:.0e}", standing))
    # Go2: the MJCF against the URDF of example-robot-data, same joint angles.
    go2x, go2u = os.path.join(out, "mjcf_go2"), os.path.join(out, "go2")
    if os.path.isdir(go2x) and os.path.isdir(go2u):
        angles = {f"{l}_{j}_joint": v for l in ["FL", "FR", "RL", "RR"] for j, v in [("hip", 0.0), ("thigh", 0.9), ("calf", -1.8)]}
        feet = []
        for folder in (go2x, go2u):
            with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
                json.dump({"kind": "kinematics", "model": os.path.join(folder, "model.toml"), "joint_positions": angles}, f)
            feet.append(json.loads(run([args.legfeas, "eval", f.name]).stdout))
            os.unlink(f.name)
        d = max(np.abs(np.array(feet[0]["limbs"][l]["foot_position"]) - np.array(feet[1]["limbs"][l]["foot_position"])).max() for l in ["lf", "rf", "lh", "rh"])
        dm = abs(feet[0]["mass"] - feet[1]["mass"])
        print(f"Go2 MJCF vs URDF (example-robot-data), hip 0, thigh 0.9, calf -1.8: feet differ by {d * 1000:.2f} mm at most, mass by {dm:.3f} kg")
        if d > 0.01:
            failures.append(f"go2: the MJCF and URDF feet differ by {d:.4f} m")
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--legfeas", default="target/release/legfeas")
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument("--configs", type=int, default=4, help="random configurations per robot")
    ap.add_argument("--only", help="only robots whose name contains this")
    args = ap.parse_args()
    root = robots_dir()
    rng = np.random.default_rng(7)
    tmp = tempfile.TemporaryDirectory(prefix="legfeas-import-")  # removed at exit
    out = tmp.name
    failures, rows = [], []
    for name, urdf, srdf in robots(root):
        if args.only and args.only not in name:
            continue
        r = run([args.legfeas, "model", "import", urdf, "--srdf", srdf, "--name", name, "--out", out])
        if r.returncode != 0:
            failures.append(f"{name}: import failed: {r.stderr.strip()}")
            rows.append((name, "import failed", "", "", ""))
            continue
        folder = os.path.join(out, name)
        side = tomllib.load(open(os.path.join(folder, "model.toml"), "rb"))
        notes = [l for l in open(os.path.join(folder, "model.toml")) if l.startswith("# Note")]
        model = pin.buildModelFromUrdf(urdf)
        limits = {}
        for j in range(1, model.njoints):
            iq, nq = model.joints[j].idx_q, model.joints[j].nq
            lo, hi = (model.lowerPositionLimit[iq], model.upperPositionLimit[iq]) if nq == 1 else (-np.pi, np.pi)
            limits[model.names[j]] = (max(lo, -np.pi), min(hi, np.pi))
        configs = [{j: v for l in side["limb"] for j, v in zip(l["joints"], l["default"])}]
        for _ in range(args.configs):
            configs.append(
                {j: float(rng.uniform(*limits[j])) for l in side["limb"] for j in l["joints"]}
            )
        worst = worst_over(args, name, urdf, folder, side, configs, failures)
        show = run([args.legfeas, "model", "show", folder])
        standing = next((l.strip() for l in show.stdout.splitlines() if l.strip().startswith("standing")), show.stderr.strip())
        rows.append((name, f"{len(side['limb'])} limbs", f"{max(worst.values()) if worst else float('nan'):.1e}", f"{len(notes)} notes", standing))
    rows.extend(check_mjcf(args, rng, out, failures))
    # Detection without the SRDF gives the SRDF's limbs on the quadrupeds.
    for name in ["a1", "anymal_b", "anymal_c", "b1", "go1", "go2", "hyq", "solo12"]:
        folder = os.path.join(out, name)
        if not os.path.isdir(folder):
            continue
        side = tomllib.load(open(os.path.join(folder, "model.toml"), "rb"))
        urdf = os.path.join(folder, side.get("description", side.get("urdf")))
        r = run([args.legfeas, "model", "import", urdf, "--name", name + "_detected", "--out", out])
        if r.returncode != 0:
            failures.append(f"{name}: detection failed: {r.stderr.strip()}")
            continue
        det = tomllib.load(open(os.path.join(out, name + "_detected", "model.toml"), "rb"))
        key = lambda s: sorted((l["name"], l["foot"], tuple(l["joints"])) for l in s["limb"])
        same = key(det) == key(side)
        print(f"detected limbs of {name}: {'the same as the SRDF import' if same else 'DIFFERENT'}")
        if not same:
            failures.append(f"{name}: detected limbs {key(det)} differ from the SRDF's {key(side)}")
    w = [max(len(str(r[i])) for r in rows) for i in range(5)]
    for r in rows:
        print("  ".join(str(c).ljust(w[i]) for i, c in enumerate(r)))
    for f in failures:
        print("FAIL", f)
    failed = {f.split(":")[0] for f in failures}
    print(f"{len(rows) - len(failed & {r[0] for r in rows})} passed, {len(failed)} failed")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
