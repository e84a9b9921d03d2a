"""The distribution: ``python -m build`` makes an sdist and a wheel that carry the thesis arms'
URDFs and READMEs, and the wheel, installed into a fresh venv, runs from outside the source tree.

The wheel goes in without its dependencies, which the fresh venv finds in this venv's
site-packages (its ``.pth`` files but the editable armguard's): resolving them again from the
index took a CI run 100 s and tested pip. What armguard owns is checked instead: the wheel
declares pyproject's dependencies, and every one is installed at a version they allow. The
commands run in a temporary folder, with the source tree nowhere on the path.
"""

from __future__ import annotations

import json
import os
import site
import subprocess
import sys
import tarfile
import venv
import zipfile
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

pytestmark = pytest.mark.network  # python -m build fetches setuptools into its isolated env

ROOT = Path(__file__).resolve().parent.parent
ARMS = ("planar_2link", "crs_3dof")
DATA = [f"robots/{arm}/{arm}.urdf" for arm in ARMS] + [f"robots/{arm}/README.md" for arm in ARMS]


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [sys.executable, "-m", "build", "--outdir", str(out), str(ROOT)],
        check=True,
        capture_output=True,
    )
    return out


def _clean_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MPLBACKEND"] = "Agg"
    return env


@pytest.mark.slow
def test_the_sdist_and_the_wheel_carry_the_thesis_arms(built):
    version = metadata.version("armguard")
    (wheel,) = built.glob(f"armguard-{version}-py3-none-any.whl")
    (sdist,) = built.glob(f"armguard-{version}.tar.gz")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert set(DATA) <= names, set(DATA) - names
    entry = zipfile.ZipFile(wheel).read(f"armguard-{version}.dist-info/entry_points.txt")
    assert b"armguard = controllers.cli:main" in entry
    inside = {n.split("/", 1)[1] for n in tarfile.open(sdist).getnames() if "/" in n}
    assert set(DATA) <= inside and "README.md" in inside


def _dependencies_from(env_dir: Path) -> None:
    """Let the venv at ``env_dir`` import this venv's packages, as if pip had installed them."""
    (inside,) = env_dir.glob("lib/python*/site-packages")
    (here,) = site.getsitepackages()
    lines = [here]  # "0-" sorts first: the other .pth files import from that folder
    (inside / "0-dependencies.pth").write_text("\n".join(lines) + "\n")
    for pth in Path(here).glob("*.pth"):
        if not pth.name.startswith("__editable__"):  # the source tree's armguard stays out
            (inside / pth.name).write_text(pth.read_text())


def test_the_wheel_declares_pyproject_s_dependencies(built):
    (wheel,) = built.glob("armguard-*.whl")
    version = metadata.version("armguard")
    text = zipfile.ZipFile(wheel).read(f"armguard-{version}.dist-info/METADATA").decode()
    declared = {
        line.split(":", 1)[1].strip()
        for line in text.splitlines()
        if line.startswith("Requires-Dist:") and "extra ==" not in line
    }
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert {str(Requirement(d)) for d in declared} == {
        str(Requirement(d)) for d in project["dependencies"]
    }


@pytest.mark.slow
def test_the_wheel_installs_into_a_fresh_venv_and_runs(built, tmp_path):
    (wheel,) = built.glob("armguard-*.whl")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=False)
    bin_dir = env_dir / "bin"
    pip = [sys.executable, "-m", "pip", "--python", str(bin_dir / "python"), "install"]
    subprocess.run(
        [*pip, "--quiet", "--no-deps", "--disable-pip-version-check", str(wheel)],
        check=True,
        env=_clean_env(),
    )
    _dependencies_from(env_dir)
    work = tmp_path / "elsewhere"
    work.mkdir()

    def armguard(*args: str) -> str:
        done = subprocess.run(
            [str(bin_dir / "armguard"), *args],
            cwd=work,
            env=_clean_env(),
            capture_output=True,
            text=True,
        )
        assert done.returncode == 0, done.stderr
        return done.stdout

    assert armguard("--version").strip() == f"armguard {metadata.version('armguard')}"
    assert "all quantities agree" in armguard("check")
    armguard("run", "fig4_8", "--method", "single-step", "--no-plot", "--no-progress")
    metrics = json.loads((work / "out" / "fig4_8" / "metrics.json").read_text())["metrics"]
    assert metrics["max_penetration"] <= 5e-5 and metrics["max_deviation"] < 0.05  # m
    where = subprocess.run(
        [str(bin_dir / "python"), "-c", "import robots; print(robots.__file__)"],
        cwd=work,
        env=_clean_env(),
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert str(env_dir) in where and str(ROOT) not in where  # the wheel's, not the tree's
    check = (
        "from importlib import metadata; from packaging.requirements import Requirement\n"
        "for text in metadata.requires('armguard'):\n"
        "    r = Requirement(text)\n"
        "    if r.marker is None or r.marker.evaluate({'extra': ''}):\n"
        "        v = metadata.version(r.name)\n"
        "        assert r.specifier.contains(v, prereleases=True), (text, v)\n"
        "print('satisfied')"
    )
    done = subprocess.run(
        [str(bin_dir / "python"), "-c", check],
        cwd=work,
        env=_clean_env(),
        capture_output=True,
        text=True,
    )
    assert done.stdout.strip() == "satisfied", done.stderr
