"""Shared fixtures: the repository, the CLI binary, the CLI's own answers."""

import json
import os
import shutil
import subprocess
import tempfile

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
JOBS = os.path.join(ROOT, "jobs")


def legfeas_bin():
    b = os.environ.get("LEGFEAS") or os.path.join(ROOT, "target", "release", "legfeas")
    if not os.path.exists(b):
        pytest.skip(f"the CLI binary {b} is not built (cargo build --release)")
    return b


@pytest.fixture(scope="session")
def cli():
    """Runs the CLI; returns its stdout."""
    b = legfeas_bin()

    def call(*args, cwd=ROOT):
        r = subprocess.run([b, *args], cwd=cwd, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        return r.stdout

    return call


@pytest.fixture(scope="session")
def cli_eval(cli):
    """The CLI's answer to a problem file of jobs/ (parsed JSON), cached."""
    cache = {}

    def answer(name):
        if name not in cache:
            cache[name] = json.loads(cli("eval", os.path.join(JOBS, name)))
        return cache[name]

    return answer


def problem(name):
    with open(os.path.join(JOBS, name)) as f:
        return json.load(f)


@pytest.fixture
def tmp(request):
    """A scratch folder removed after the test."""
    d = tempfile.mkdtemp(prefix="legfeas-py-")
    yield d
    shutil.rmtree(d, ignore_errors=True)
