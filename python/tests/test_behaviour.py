"""Statuses, errors, the batch forms, the GIL, runs stopped by Ctrl-C and resumed, datasets."""

import os
import shutil
import signal
import threading
import time

import numpy as np
import pytest

import legfeas
from conftest import JOBS, ROOT

FEET = {"lf": [0.37, 0.33, 0.0], "rf": [0.37, -0.33, 0.0],
        "lh": [-0.37, 0.33, 0.0], "rh": [-0.37, -0.33, 0.0]}


@pytest.fixture(scope="module")
def hyq():
    return legfeas.Robot.load("hyq")


def test_robot_properties(hyq):
    assert hyq.name == "hyq" and hyq.limbs == ["lf", "rf", "lh", "rh"]
    assert hyq.source == "hyq" and hyq.trunk_link
    assert len(hyq.joints) == 12
    lim = hyq.limits["lf_kfe_joint"]
    assert lim["limb"] == "lf" and lim["lower"] < lim["upper"] and lim["torque_min"] < 0 < lim["torque_max"]
    scaled = hyq.with_overrides({"torque_scale": {"kfe": 0.5}})
    assert scaled.limits["lf_kfe_joint"]["torque_max"] == pytest.approx(0.5 * lim["torque_max"])
    assert scaled.overrides == {"torque_scale": {"kfe": 0.5}} and hyq.overrides == {}
    # the mass is the sum of the bodies that the kinematics answer reports too
    assert hyq.kinematics()["mass"] == pytest.approx(hyq.mass)


def test_bare_mjcf_loads_as_the_imported_model():
    """A bare MJCF is imported in memory exactly as `legfeas model import` imported the
    shipped folder (no hand edits): same limbs, same kinematics."""
    bare = legfeas.Robot.load(os.path.join(ROOT, "models", "go2_mjcf", "go2.xml"), name="go2_mjcf")
    folder = legfeas.Robot.load(os.path.join(ROOT, "models", "go2_mjcf"))
    assert bare.limbs == folder.limbs and bare.joints == folder.joints
    assert bare.mass == folder.mass
    kb, kf = bare.kinematics(), folder.kinematics()
    for limb in bare.limbs:
        assert np.array_equal(kb["limbs"][limb]["foot_position"], kf["limbs"][limb]["foot_position"])
        assert np.array_equal(kb["limbs"][limb]["jacobian"], kf["limbs"][limb]["jacobian"])


@pytest.mark.parametrize("name,urdf,srdf", [("go2", "go2.urdf", "go2.srdf"),
                                             ("talos", "talos_reduced.urdf", "talos.srdf")])
def test_bare_urdf_with_srdf_loads_as_the_shipped_import(name, urdf, srdf):
    """A URDF with its SRDF, imported in memory, is the shipped model that `legfeas model
    import` made of the same files: same limbs, joints, limits, default pose, kinematics."""
    d = os.path.join(ROOT, "models", name)
    bare = legfeas.Robot.load(os.path.join(d, urdf), srdf=os.path.join(d, srdf), name=name)
    shipped = legfeas.Robot.load(name)
    assert bare.limbs == shipped.limbs and bare.joints == shipped.joints
    assert bare.limits == shipped.limits and bare.mass == shipped.mass
    for limb in bare.limbs:
        assert np.array_equal(bare.limb_info[limb]["default"], shipped.limb_info[limb]["default"])
    kb, ks = bare.kinematics(), shipped.kinematics()
    assert np.array_equal(kb["com"], ks["com"])
    for limb in bare.limbs:
        assert np.array_equal(kb["limbs"][limb]["jacobian"], ks["limbs"][limb]["jacobian"])
    with pytest.raises(legfeas.InputError, match="srdf"):
        legfeas.Robot.load(name, srdf=os.path.join(d, srdf))


def test_statuses_not_exceptions(hyq):
    far = hyq.stance([0, 0, 5.8], FEET, 0.7)
    assert far.status == "ik_unreachable" and "lf" in far.detail
    r = legfeas.region(far)
    assert r.status == "ik_unreachable" and r.vertices.shape == (0, 2) and r.area == 0.0
    assert np.isnan(r.margin([0.0, 0.0])) and not r.contains([0.0, 0.0])
    assert r.chebyshev_centre is None
    # analytic: on flat ground with gravity alone, the friction region is the support
    # polygon whatever mu (no horizontal force is needed), 0.74 m × 0.66 m
    flat = legfeas.region(hyq.stance([0, 0, 0.58], FEET, 0.0), "friction")
    assert flat.status == "ok" and flat.area == pytest.approx(0.74 * 0.66, rel=1e-9)
    # no friction and a horizontal push: nothing balances it
    push = hyq.stance([0, 0, 0.58], FEET, 0.0, external_force=[50.0, 0.0, 0.0])
    assert legfeas.region(push, "friction").status == "empty"
    # a raw stance on two points: the friction region is the segment between them
    st = legfeas.raw_stance(10.0, [{"position": [0, 0, 0], "mu": 0.5}, {"position": [1, 0, 0], "mu": 0.5}])
    seg = legfeas.region(st, "friction")
    assert seg.status == "degenerate" and seg.area == pytest.approx(0.0, abs=1e-9)


def test_margin_and_contains_vectorised(hyq):
    r = legfeas.region(hyq.stance([0, 0, 0.58], FEET, 0.7))
    pts = np.random.default_rng(1).uniform(-0.6, 0.6, size=(500, 2))
    d = r.margin(pts)
    assert d.shape == (500,) and d.dtype == np.float64
    inside = r.contains(pts)
    assert inside.dtype == np.bool_ and np.array_equal(inside, d >= 0)
    assert np.array_equal(d, np.array([r.margin(p) for p in pts]))
    # analytic check: the margin of a vertex is 0, of the Chebyshev centre its radius
    assert np.allclose(r.margin(r.vertices), 0.0, atol=1e-12)
    c, radius = r.chebyshev_centre
    assert r.margin(c) == pytest.approx(radius, rel=1e-9)


def test_bad_input_names_the_key(hyq):
    cases = [
        (lambda: hyq.stance([0, 0, 0.58], dict(FEET, lf={"position": [0.37, 0.33, 0], "mu": float("nan")}), 0.7),
         "feet.lf.mu: is NaN"),
        (lambda: hyq.stance([0, 0, 0.58], FEET), "feet.lf.mu: missing"),
        (lambda: hyq.stance([0, 0, 1e300], FEET, 0.7), "trunk.position"),
        (lambda: hyq.stance([0, 0, 0.58], dict(FEET, xx=[0, 0, 0]), 0.7), "feet.xx.limb"),
        (lambda: hyq.stance([0, 0, 0.58], FEET, 0.7, payload=-3.0), "payload.mass"),
        (lambda: hyq.stance([0, 0, 0.58], dict(FEET, lf={"position": [0, 0, 0], "mu": 0.5, "colour": 1}), 0.7),
         "feet.lf.colour: unknown field"),
        (lambda: hyq.with_overrides({"torque_scale": {"kfe": -1.0}}), "torque_scale"),
        (lambda: legfeas.Robot.load("hyk"), 'did you mean "hyq"'),
        (lambda: legfeas.Robot.load("x" * 10_000_000), "source"),
        (lambda: legfeas.region(hyq.stance([0, 0, 0.58], FEET, 0.7), "feasable"), "kind"),
        (lambda: legfeas.eval({"kind": "feasible"}), "mass"),
        (lambda: legfeas.eval({"kind": "limit_cycle", "stance_times": [float("inf")]}), "Infinity"),
        (lambda: hyq.stances([0, 0, 0.58], FEET, 0.7, trunk_positions=[[0, 0, 0.58], [0, 0, np.nan]]),
         "trunk_positions[1]"),
        (lambda: legfeas.run(os.path.join(JOBS, "hyq_fwp.json")), "eval"),
    ]
    for call, words in cases:
        with pytest.raises(legfeas.InputError) as e:
            call()
        assert isinstance(e.value, ValueError) and isinstance(e.value, legfeas.Error)
        assert words in str(e.value), (words, str(e.value))


def test_batch_equals_single_calls_and_threads_agree(hyq):
    n = 10_000
    rng = np.random.default_rng(7)
    pos = np.c_[rng.uniform(-0.1, 0.1, n), rng.uniform(-0.05, 0.05, n), rng.uniform(0.5, 0.62, n)]
    pay = rng.uniform(0.0, 40.0, n)
    sts = hyq.stances([0, 0, 0.58], FEET, 0.7, trunk_positions=pos, payloads=pay,
                      payload={"mass": 0.0, "position": [0.1, 0.0, 0.1]})
    assert len(sts) == n
    batch = legfeas.regions(sts, "feasible")
    for i in range(n):
        single = hyq.stance({"position": pos[i]}, FEET, 0.7,
                            payload={"mass": pay[i], "position": [0.1, 0.0, 0.1]})
        assert np.array_equal(single.com, sts[i].com)
        r = legfeas.region(single, "feasible")
        assert r.status == batch[i].status
        assert np.array_equal(r.vertices, batch[i].vertices), i
    one = legfeas.regions(sts[:500], "feasible", threads=1)
    two = legfeas.regions(sts[:500], "feasible", threads=2)
    assert all(np.array_equal(a.vertices, b.vertices) for a, b in zip(one, two))


def test_gil_is_released_during_a_batch(hyq):
    sts = hyq.stances([0, 0, 0.58], FEET, 0.7,
                      trunk_positions=np.c_[np.linspace(-0.1, 0.1, 3000), np.zeros(3000), np.full(3000, 0.58)])
    ticks = []
    stop = threading.Event()

    def counter():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=counter)
    t.start()
    time.sleep(0.01)
    start = len(ticks)
    t0 = time.perf_counter()
    legfeas.regions(sts, "feasible", threads=1)
    elapsed = time.perf_counter() - t0
    during = len(ticks) - start
    stop.set()
    t.join()
    # with the GIL held the thread could not tick at all during the batch
    assert elapsed > 0.05
    assert during >= 0.3 * elapsed / 0.0011, (during, elapsed)


def copy_job(tmp, name, chunk_size=None):
    src = os.path.join(JOBS, name)
    text = open(src).read()
    if chunk_size is not None:
        text = text.replace("chunk_size = 8", f"chunk_size = {chunk_size}")
    dst = os.path.join(tmp, name)
    with open(dst, "w") as f:
        f.write(text)
    return dst


def big_job(tmp):
    """A job of 40 000 HyQ regions (1–3 s on one thread): long enough that a run has
    several groups of writes to stop between (a thread writes what it computed once it holds
    0.5 s of work, and progress is reported per group written)."""
    text = open(os.path.join(ROOT, "benches", "jobs", "sweep_2000.toml")).read()
    xs = ", ".join(f"{-0.15 + 0.3 * i / 3999:.6f}" for i in range(4000))
    lines = [f'"trunk.x" = [{xs}]' if l.startswith('"trunk.x"') else l for l in text.splitlines()]
    text = "\n".join(l for l in lines if not l.startswith("output ="))
    path = os.path.join(tmp, "big.toml")
    with open(path, "w") as f:
        f.write(text + "\n")
    return path


def read_rows(out):
    pq = pytest.importorskip("pyarrow.parquet")
    t = legfeas.open_dataset(out)
    keys = [c for c in t.column_names if c != "compute_time_us"]  # wall-clock, not results
    return t.sort_by([("task_id", "ascending"), ("analysis", "ascending")]).select(keys)


def test_run_interrupted_by_ctrl_c_then_resumed(tmp, cli):
    """A SIGINT during run raises KeyboardInterrupt after a clean stop; the next run resumes
    and the dataset equals the CLI's run of the same job."""
    pytest.importorskip("pyarrow")
    job = big_job(tmp)
    out = os.path.join(tmp, "py")
    plan = legfeas.plan(job)
    total = plan["tasks"]
    seen = []

    def progress(n):
        seen.append(n)
        if len(seen) == 1:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        legfeas.run(job, threads=1, output=out, progress=progress)
    done_before = sum(seen)
    assert 0 < done_before < total
    assert not os.path.exists(os.path.join(out, ".lock"))
    again = []
    s = legfeas.run(job, threads=2, output=out, progress=again.append)
    # every chunk reported before the stop is kept (and the group in flight then); the
    # chunks are full (40 000 tasks of 8), so the two runs' tasks add up exactly
    size = plan["chunk_size"]
    assert total % size == 0
    assert s["skipped_chunks"] * size >= done_before
    assert s["skipped_chunks"] * size + s["tasks"] == total
    assert sum(again) == s["tasks"]
    ref = os.path.join(tmp, "cli")
    cli("run", job, "--output", ref)
    a, b = read_rows(out), read_rows(ref)
    assert a.num_rows == b.num_rows == total
    assert a.equals(b)
    assert legfeas.open_dataset(out).schema.metadata == legfeas.open_dataset(ref).schema.metadata


def test_progress_exception_stops_the_run(tmp):
    job = big_job(tmp)
    out = os.path.join(tmp, "o")

    def boom(n):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        legfeas.run(job, threads=1, output=out, progress=boom)
    s = legfeas.run(job, output=out)
    assert s["skipped_chunks"] >= 1 and s["by_status"]


def test_open_dataset(tmp):
    pytest.importorskip("pyarrow")
    job = copy_job(tmp, "hyq_payload_knee.toml")
    out = os.path.join(tmp, "d")
    p = legfeas.plan(job)
    s = legfeas.run(job, output=out)
    assert s["rows"] == 2 * p["tasks"]
    t = legfeas.open_dataset(out)
    assert t.num_rows == s["rows"]
    meta = {k.decode(): v.decode() for k, v in t.schema.metadata.items()}
    assert any(p["fingerprint"] in v for v in meta.values())
    # In task order whatever the order of the parts: two shards' parts, renamed so that
    # the later tasks' part sorts first, read back as the same table.
    sharded = os.path.join(tmp, "s")
    for i in (0, 1):
        legfeas.run(job, output=sharded, shard=(i, 2))
    folder = os.path.join(sharded, "regions")
    names = sorted(os.listdir(folder))
    assert len(names) >= 2
    for k, n in enumerate(reversed(names)):
        os.rename(os.path.join(folder, n), os.path.join(folder, f"{k}.parquet"))
    r = legfeas.open_dataset(sharded)
    ids = r.column("task_id").to_pylist()
    assert ids == sorted(ids) and r.num_rows == t.num_rows
    keys = [c for c in t.column_names if c != "compute_time_us"]
    assert r.select(keys).equals(t.select(keys))
    with pytest.raises(legfeas.InputError, match="limit_cycles"):
        legfeas.open_dataset(out, table="limit_cycles")
    with pytest.raises(legfeas.InputError, match="not a legfeas dataset"):
        legfeas.open_dataset(tmp)


def test_every_public_name_is_documented():
    import inspect
    for name in legfeas.__all__:
        obj = getattr(legfeas, name)
        assert inspect.getdoc(obj), name
        if inspect.isclass(obj) and obj.__module__ == "legfeas":
            for m, member in vars(obj).items():
                if not m.startswith("_") and (callable(member) or isinstance(member, property)):
                    assert inspect.getdoc(member), f"{name}.{m}"
    stubs = os.path.join(os.path.dirname(legfeas.__file__), "_legfeas.pyi")
    assert os.path.exists(stubs) and os.path.exists(os.path.join(os.path.dirname(stubs), "py.typed"))
    assert "kind" in legfeas.region.__doc__ and "feasible" in legfeas.region.__doc__


def test_dir_lists_the_api_only():
    assert dir(legfeas) == sorted(legfeas.__all__)
    for name in ("Any", "Dict", "np", "os"):
        assert name not in dir(legfeas), name


def test_stances_from_trunk_positions_alone(hyq):
    pos = np.array([[0.0, 0.0, 0.58], [0.02, 0.0, 0.58], [0.0, 0.03, 0.56]])
    alone = hyq.stances(trunk_positions=pos, feet=FEET, mu=0.6)
    given = hyq.stances([0, 0, 0.58], FEET, 0.6, trunk_positions=pos)
    assert len(alone) == 3
    for a, b in zip(alone, given):
        ra, rb = legfeas.region(a), legfeas.region(b)
        assert ra.status == rb.status == "ok"
        np.testing.assert_array_equal(ra.vertices, rb.vertices)
    assert hyq.stances(trunk_positions=np.zeros((0, 3)), feet=FEET, mu=0.6) == []
    with pytest.raises(legfeas.InputError, match="trunk"):
        hyq.stances(feet=FEET, mu=0.6)


def test_run_takes_the_shard_index_from_the_scheduler(tmp, monkeypatch):
    job = copy_job(tmp, "hyq_payload_knee.toml")
    out = os.path.join(tmp, "slurm")
    monkeypatch.setenv("SLURM_ARRAY_TASK_ID", "1")
    legfeas.run(job, output=out, shard=(None, 2))
    assert os.listdir(os.path.join(out, "manifest")) == ["shard-1-of-2.jsonl"]
    # An explicit index wins over the variable, as --shard-index does.
    legfeas.run(job, output=out, shard=(0, 2))
    assert sorted(os.listdir(os.path.join(out, "manifest"))) == [
        "shard-0-of-2.jsonl", "shard-1-of-2.jsonl"]
    monkeypatch.setenv("SLURM_ARRAY_TASK_ID", "seven")
    with pytest.raises(legfeas.InputError, match="SLURM_ARRAY_TASK_ID"):
        legfeas.run(job, output=os.path.join(tmp, "bad"), shard=(None, 2))
