"""Generates the scipy reference cases of tests/reference/scipy/ (see PROVENANCE.md).

Each case is a legfeas `eval` problem (SPEC §4.1) and its exact support values
h(a_k) = max a_k·c over the region in 64 directions, computed by one LP per direction with
scipy's HiGHS through ../shared/tools/support_lp.py (independent of legfeas).

    python3 tests/reference/scipy/generate.py ../shared/tools
"""
import json, math, os, sys

sys.path.insert(0, sys.argv[1] if len(sys.argv) > 1 else '../shared/tools')
from support_lp import support  # noqa: E402

here = os.path.dirname(os.path.abspath(__file__))
hyq = json.load(open(os.path.join(here, '..', 'shared', 'hyq_flat4_mu08_feasible.problem.json')))


def leg(i, tmax=(50.0, 100.0, 100.0), tmin=None, g=(0.0, 0.0, 0.0)):
    a = json.loads(json.dumps(hyq['contacts'][i]['actuation']))
    a['torque_max'] = list(tmax)
    a['torque_min'] = list(tmin) if tmin else [-t for t in tmax]
    a['gravity_torque'] = list(g)
    return a


cases = {}
# 1. HyQ three-stance (right hind lifted), asymmetric limits and leg gravity torques.
c = [dict(position=hyq['contacts'][i]['position'], mu=0.7, actuation=leg(i, (60, 110, 90), (-45, -100, -120), (1.5, -3.0, 0.8)))
     for i in range(3)]
cases['hyq_tri3_feasible'] = dict(kind='feasible', mass=85.0, contacts=c)
cases['hyq_tri3_actuation'] = dict(kind='actuation', mass=85.0, contacts=c)
cases['hyq_tri3_friction'] = dict(kind='friction', mass=85.0, contacts=[dict(position=x['position'], mu=0.7) for x in c])
# 2. Steps: feet at different heights, tilted normals, an external push and torque.
c = []
heights = [0.1, -0.05, 0.0, 0.15]
normals = [[0.0, -0.2, 1.0], [0.1, 0.0, 1.0], [0.0, 0.0, 1.0], [-0.15, 0.1, 1.0]]
for i in range(4):
    p = list(hyq['contacts'][i]['position']); p[2] += heights[i]
    n = normals[i]; ln = math.sqrt(sum(v * v for v in n)); n = [v / ln for v in n]
    c.append(dict(position=p, normal=n, mu=0.6, actuation=leg(i, (45, 90, 95), None, (0.5, 2.0, -1.0))))
cases['steps4_feasible_push'] = dict(kind='feasible', mass=90.0, external_force=[30.0, -15.0, 0.0],
                                     external_torque=[2.0, -3.0, 1.0], com_height=0.55, contacts=c)
cases['steps4_friction_inner8'] = dict(kind='friction', mass=90.0, friction=dict(model='pyramid_inner', edges=8),
                                       external_force=[30.0, -15.0, 0.0], com_height=0.55,
                                       contacts=[dict(position=x['position'], normal=x['normal'], mu=0.6) for x in c])
# 3. Friction with capped normal forces (the "clamped cone" of thesis §6-2).
cases['flat4_friction_fmax'] = dict(kind='friction', mass=90.0, contacts=[
    dict(position=[0.36, 0.21, 0.0], mu=0.5, max_normal_force=350.0),
    dict(position=[0.36, -0.21, 0.0], mu=0.5, max_normal_force=350.0),
    dict(position=[-0.36, 0.21, 0.0], mu=0.5, max_normal_force=250.0),
    dict(position=[-0.36, -0.21, 0.0], mu=0.5, max_normal_force=400.0)])

# 4. A climbing stance: two feet on a rung, one bilateral hand gripping a higher rung
#    (no friction limit, can pull, torque-limited).
hand = dict(position=[0.35, 0.0, 0.6], normal=[-1.0, 0.0, 0.0], mu=0.5, kind='bilateral',
            actuation=dict(jacobian=[[0.0, -0.3, -0.2], [0.4, 0.0, 0.05], [0.1, 0.35, -0.1]],
                           torque_max=[40.0, 60.0, 50.0], gravity_torque=[0.0, 1.0, 0.5]))
feet = [dict(position=[-0.1, 0.2, 0.0], mu=0.6, actuation=leg(0, (50, 100, 100))),
        dict(position=[-0.1, -0.2, 0.0], mu=0.6, actuation=leg(1, (50, 100, 100)))]
cases['climb_bilateral_feasible'] = dict(kind='feasible', mass=40.0, contacts=feet + [hand])
cases['climb_bilateral_actuation'] = dict(kind='actuation', mass=40.0, contacts=feet + [hand])

for name, prob in cases.items():
    out = []
    for k in range(64):
        th = 2 * math.pi * k / 64
        a = (math.cos(th), math.sin(th))
        v, st = support(prob, a)
        out.append(dict(direction=list(a), support=v, status=st))
    json.dump(prob, open(os.path.join(here, name + '.problem.json'), 'w'), indent=1)
    json.dump(dict(source='scipy HiGHS via shared/tools/support_lp.py, 64 directions', support=out),
              open(os.path.join(here, name + '.support.json'), 'w'), indent=1)
    print(name, sum(1 for o in out if o['status'] == 'optimal'), 'optimal of 64')
