"""Kinematics reference data for the shipped models (quadrupeds and the G1 humanoid), computed with Pinocchio
(independent of legfeas). See tests/reference/PROVENANCE.md.

    pip install pin==4.1.0
    python3 tests/reference/pinocchio/generate.py

For each model in models/ and several joint configurations per leg (the default pose and
seeded random ones within the joint limits): foot positions, 3x3 foot Jacobians in
world-aligned axes (LOCAL_WORLD_ALIGNED, linear part), leg gravity torques (generalised
gravity of the fixed-base model restricted to each leg's joints), total mass and whole-body
CoM; the trunk at the identity pose.
"""
import json, os, random
import numpy as np
import pinocchio as pin

here = os.path.dirname(os.path.abspath(__file__))
models = os.path.join(here, '..', '..', '..', 'models')
try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib

out = {'source': f'Pinocchio {pin.__version__}, floating base at the identity (the URDF root frame); '
                 'see tests/reference/pinocchio/generate.py', 'models': {}}
for name in ['hyq', 'anymal_b', 'solo12', 'g1']:
    side = tomllib.load(open(os.path.join(models, name, 'model.toml'), 'rb'))
    urdf = os.path.join(models, name, side['urdf'])
    model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())  # base at the identity
    data = model.createData()
    # The sidecar's trunk link must coincide with the URDF root for these models.
    rng = random.Random(1234)
    configs = []
    for k in range(6):
        q = pin.neutral(model)
        for limb in side['limb']:
            for j, (jn, d) in enumerate(zip(limb['joints'], limb['default'])):
                jid = model.getJointId(jn)
                lo = model.lowerPositionLimit[model.idx_qs[jid]]
                hi = model.upperPositionLimit[model.idx_qs[jid]]
                if k == 0:
                    v = d
                else:
                    v = d + rng.uniform(-0.35, 0.35)
                    v = min(max(v, max(lo, -3.0)), min(hi, 3.0))
                q[model.idx_qs[jid]] = v
        for jn, v in side.get('frozen', {}).items():
            q[model.idx_qs[model.getJointId(jn)]] = v
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        g = pin.computeGeneralizedGravity(model, data, q)
        com = pin.centerOfMass(model, data, q)
        mass = pin.computeTotalMass(model)
        limbs = {}
        for limb in side['limb']:
            fid = model.getFrameId(limb['foot'])
            J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            # A contact point offset from the foot frame (sidecar foot_offset): p = o + R d,
            # its linear Jacobian J_v - [R d]x J_w.
            d = data.oMf[fid].rotation @ np.array(limb.get('foot_offset', [0.0, 0.0, 0.0]))
            Jp = J[:3] - pin.skew(d) @ J[3:]
            idx = [model.idx_vs[model.getJointId(jn)] for jn in limb['joints']]
            limbs[limb['name']] = {
                'joint_positions': [float(q[model.idx_qs[model.getJointId(jn)]]) for jn in limb['joints']],
                'foot_position': (data.oMf[fid].translation + d).tolist(),
                'jacobian': Jp[:, idx].tolist(),
                'gravity_torque': [float(g[i]) for i in idx],
            }
        configs.append({'mass': float(mass), 'com': com.tolist(), 'limbs': limbs})
    out['models'][name] = configs
json.dump(out, open(os.path.join(here, 'kinematics.json'), 'w'), indent=1)
print('wrote', {k: len(v) for k, v in out['models'].items()})
