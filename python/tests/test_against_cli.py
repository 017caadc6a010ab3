"""Every function against the CLI's `legfeas eval` answer on the shipped examples:
bit-identical numbers (the package and the CLI run the same engine on the same validated
problem), and the arrays' shapes, dtypes and layout."""

import glob
import json
import os

import numpy as np
import pytest

import legfeas
from conftest import JOBS, problem


def feet_of(p):
    return {c["limb"]: {k: v for k, v in c.items() if k != "limb"} for c in p["contacts"]}


def robot_of(p):
    r = legfeas.Robot.load(p["model"])
    return r.with_overrides(p["overrides"]) if "overrides" in p else r


def check_array(a, shape_tail):
    assert isinstance(a, np.ndarray)
    assert a.dtype == np.float64
    assert a.flags["C_CONTIGUOUS"]
    assert a.shape[1:] == shape_tail


@pytest.mark.parametrize("name", sorted(os.path.basename(f) for f in glob.glob(os.path.join(JOBS, "*.json"))))
def test_eval_dict_is_the_cli_answer(name, cli_eval):
    """legfeas.eval(dict) gives the CLI's JSON answer exactly, for every example problem."""
    assert legfeas.eval(problem(name), base=JOBS) == cli_eval(name)


def test_model_region_is_the_cli_answer(cli_eval):
    p = problem("hyq_model_feasible.json")
    ans = cli_eval("hyq_model_feasible.json")
    st = robot_of(p).stance(trunk=p["trunk"], feet=feet_of(p), payload=p["payload"])
    assert st.status == "ok" and st.detail is None
    r = legfeas.region(st, "feasible")
    check_array(r.vertices, (2,))
    check_array(r.outer_vertices, (2,))
    assert np.array_equal(r.vertices, np.array(ans["vertices"]))
    assert np.array_equal(r.outer_vertices, np.array(ans["outer_vertices"]))
    assert r.area == ans["area"] and r.outer_area == ans["outer_area"]
    assert r.solves == ans["solves"] and r.status == ans["status"] == "ok"
    assert r.margin() == ans["margin"]
    assert np.array_equal(st.com, np.array(ans["com"]))
    assert st.mass == ans["mass"]
    for limb, q in ans["joint_positions"].items():
        assert np.array_equal(st.joint_positions[limb], np.array(q))
    c, radius = r.chebyshev_centre
    assert np.array_equal(c, np.array(ans["chebyshev"]["center"]))
    assert radius == ans["chebyshev"]["radius"]


@pytest.mark.parametrize("name", ["hyq_feasible.json", "hyq_tri3_feasible.json"])
def test_raw_region_is_the_cli_answer(name, cli_eval):
    p = problem(name)
    ans = cli_eval(name)
    kind = p.pop("kind")
    st = legfeas.raw_stance(**p)
    r = legfeas.region(st, kind)
    assert np.array_equal(r.vertices, np.array(ans["vertices"]).reshape(-1, 2))
    assert r.area == ans["area"] and r.status == ans["status"]
    if "margin" in ans:
        assert r.margin() == ans["margin"]
    # numpy arrays in place of the lists give the same stance
    for c in p["contacts"]:
        c["position"] = np.array(c["position"])
        if "actuation" in c:
            c["actuation"]["jacobian"] = np.array(c["actuation"]["jacobian"])
    assert np.array_equal(legfeas.region(legfeas.raw_stance(**p), kind).vertices, r.vertices)


def test_global_region_is_the_cli_answer(cli_eval):
    p = problem("hyq_global_sip.json")
    ans = cli_eval("hyq_global_sip.json")
    g = legfeas.global_region(robot_of(p), feet_of(p), height=p["trunk"]["height"],
                              rpy=p["trunk"]["rpy"], method=p["method"], region=p["region"],
                              directions=p["directions"], payload=p["payload"])
    assert g.status == ans["status"] and g.area == ans["area"]
    assert np.array_equal(g.vertices, np.array(ans["vertices"]))
    assert g.answer == ans
    # queries on the polygon: the Chebyshev centre is inside, far points are not
    c, radius = g.chebyshev_centre
    assert radius > 0 and g.contains(c) and g.margin(c) == pytest.approx(radius, rel=1e-9)
    assert not g.contains([10.0, 10.0]) and g.margin([10.0, 10.0]) < 0


@pytest.mark.parametrize("method, keys", [
    ("trace", {"resolution": 0.005}),
    ("voronoi", {"samples": 100, "refine": 0.7}),
])
def test_methods_agree_with_sip(cli_eval, method, keys):
    """The trace (the boundary followed by membership), the refined Voronoi (the boundary
    bracketed between samples) and SIP are different methods: the same region's area to
    0.5 %."""
    p = problem("hyq_global_sip.json")
    sip = cli_eval("hyq_global_sip.json")
    g = legfeas.global_region(robot_of(p), feet_of(p), height=p["trunk"]["height"],
                              rpy=p["trunk"]["rpy"], method=method, region=p["region"],
                              payload=p["payload"], **keys)
    assert g.status == "ok"
    assert g.area == pytest.approx(sip["area"], rel=0.005)
    a = g.answer
    assert a["area_inner"] <= a["area"] <= a["area_outer"]
    assert a["samples_count"]["feasible"] > 0


def test_volume_is_the_cli_answer(cli_eval):
    p = problem("hyq_volume.json")
    ans = cli_eval("hyq_volume.json")
    v = legfeas.volume(robot_of(p), feet_of(p), heights=p["heights"], rpy=p["trunk"]["rpy"],
                       method=p["method"], region=p["region"], directions=p["directions"],
                       payload=p["payload"])
    assert v["volume"] == ans["volume"]
    assert len(v["slices"]) == len(ans["slices"])
    for s, a in zip(v["slices"], ans["slices"]):
        assert np.array_equal(s["region"].vertices, np.array(a["vertices"]).reshape(-1, 2))
        assert s["height"] == a["height"]


def test_reachable_region_is_the_cli_answer(cli_eval):
    p = problem("hyq_reachable.json")
    ans = cli_eval("hyq_reachable.json")
    r = legfeas.reachable_region(robot_of(p), {c["limb"]: c["position"] for c in p["contacts"]},
                                 height=p["trunk"]["height"], rpy=p["trunk"]["rpy"],
                                 directions=p["directions"], payload=p["payload"])
    assert r.status == ans["status"]
    assert np.array_equal(r.vertices, np.array(ans["vertices"]))


def test_wrench_polytopes_are_the_cli_answer(cli_eval):
    p = problem("hyq_fwp.json")
    ans = cli_eval("hyq_fwp.json")
    keys = {k: v for k, v in p.items() if k not in ("kind", "contacts", "wrenches")}
    w = legfeas.wrench_polytopes(contacts=p["contacts"], wrenches=p["wrenches"], **keys)
    assert w.answer == ans
    fwp = w.vertices("fwp")
    check_array(fwp, (6,))
    assert len(fwp) == ans["n_vertices"] and w.status("fwp") == ans["status"]
    # the vectorised factor is the answer's factor, wrench by wrench
    f = w.factor(np.array(p["wrenches"]))
    assert f.shape == (len(p["wrenches"]),)
    assert np.array_equal(f, np.array(ans["factors"], dtype=float))
    assert np.array_equal(w.factor(np.array(p["wrenches"]), "cwc"), np.array(ans["cwc_factors"], dtype=float))
    assert w.factor(p["wrenches"][0]) == ans["factors"][0]


def test_limit_cycles_are_the_cli_answer(cli_eval):
    p = problem("limit_cycle_sweep.json")
    ans = cli_eval("limit_cycle_sweep.json")
    cycles = legfeas.limit_cycles(p["stance_times"], fd_epsilon=p["fd_epsilon"])
    assert len(cycles) == len(ans["cycles"])
    for c, a in zip(cycles, ans["cycles"]):
        assert c["status"] == a["status"] and c["stance_time"] == a["stance_time"]
        assert c["max_abs_eigenvalue"] == a["max_abs_eigenvalue"]
        assert np.array_equal(c["eigenvalues"], np.array(a["eigenvalues"]))


def test_kinematics_is_the_cli_answer(tmp, cli):
    q = {"lf_kfe_joint": -1.2, "rh_hfe_joint": 0.3}
    path = os.path.join(tmp, "k.json")
    with open(path, "w") as f:
        json.dump({"kind": "kinematics", "model": "hyq", "joint_positions": q}, f)
    ans = json.loads(cli("eval", path))
    k = legfeas.Robot.load("hyq").kinematics(q)
    assert k["mass"] == ans["mass"]
    assert np.array_equal(k["com"], np.array(ans["com"]))
    for limb, a in ans["limbs"].items():
        for key, val in a.items():
            got = k["limbs"][limb][key]
            if isinstance(val, list):
                assert np.array_equal(got, np.array(val)), (limb, key)
            else:
                assert got == val, (limb, key)
