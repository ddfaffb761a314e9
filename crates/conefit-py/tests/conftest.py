"""Fixtures of the Python package's tests: the conefit command line (built by `cargo build --release`, or named
by $CONEFIT_CLI) and a small exact envelope it writes, whose true tool is known."""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]
DATA = REPO.parent / "shared" / "data"

# The exact envelope of a rotating cone with the paper's tool (L, c, w) = (0.2, 0.1, 0.03) in its model units
# (the surface is about 0.49 across), coarsely meshed so that a fit takes about a second.
TOOL = dict(length=0.2, slope=0.1, width=0.03)


@pytest.fixture(scope="session")
def cli():
    path = pathlib.Path(os.environ.get("CONEFIT_CLI", REPO / "target" / "release" / "conefit"))
    if not path.exists():
        pytest.fail(f"the conefit command line is not at {path}: run `cargo build --release` or set CONEFIT_CLI")
    return path


@pytest.fixture(scope="session")
def envelope(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("envelope") / "rotation.stl"
    subprocess.run(
        [str(cli), "synth", "--motion", "rotation", "--resolution", "81,51", "-o", str(out)],
        check=True,
        capture_output=True,
    )
    return out


@pytest.fixture(scope="session")
def surface(envelope):
    import conefit

    return conefit.Surface.open(envelope)


@pytest.fixture(scope="session")
def tool():
    import conefit

    return conefit.Tool(**TOOL)


@pytest.fixture(scope="session")
def fitted(surface, tool):
    import conefit

    return conefit.fit(surface, tool)
