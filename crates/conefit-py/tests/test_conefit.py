"""The Python package against the command line and the library's known answers: a fit from a file equals the
CLI's report.json, a fit from arrays equals a fit from the file, numpy dtypes and shapes, exceptions, the GIL
released during a fit, progress, sweeps."""

import json
import pathlib
import struct
import subprocess
import threading
import time

import numpy as np
import pytest

import conefit
from conftest import DATA, TOOL


def without_timings(report):
    report = dict(report)
    report.pop("timings_s")
    return report


def read_binary_stl(path):
    """The triangles of a binary STL as (vertices (3m, 3) float64, triangles (m, 3) int64), unwelded."""
    data = path.read_bytes()
    (count,) = struct.unpack_from("<I", data, 80)
    records = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count=count, offset=84)
    vertices = records["v"].reshape(-1, 3).astype(np.float64)
    return vertices, np.arange(3 * count, dtype=np.int64).reshape(-1, 3)


def test_fit_from_a_file_equals_the_cli_report(cli, envelope, fitted, tmp_path):
    out = tmp_path / "cli"
    subprocess.run(
        [str(cli), "fit", str(envelope), "--length", "0.2", "--slope", "0.1", "--width", "0.03", "-o", str(out), "-q"],
        check=True,
    )
    cli_report = json.loads((out / "report.json").read_text())
    assert without_timings(fitted.report()) == without_timings(cli_report)
    # The exact envelope: its true tool machines nearly all of it, within the tolerance (5e-4 of the size).
    assert fitted.selected_coverage > 0.9
    assert fitted.tolerance == pytest.approx(5e-4 * conefit.Surface.open(envelope).size)
    assert all(p.within_tolerance for p in fitted.patches if p.selected)
    # write() writes what the CLI writes, report.json the same but for the timings.
    written = fitted.write(tmp_path / "py")
    names = sorted(p.name for p in (tmp_path / "py").iterdir())
    assert names == sorted(p.name for p in out.iterdir())
    # Every file written, and the manifest of the run (which lists them).
    assert sorted([*(pathlib.Path(p).name for p in written), "conefit-files.json"]) == names
    assert without_timings(json.loads((tmp_path / "py" / "report.json").read_text())) == without_timings(cli_report)


def test_fit_from_arrays_equals_the_fit_from_the_file(envelope, fitted, tool):
    vertices, triangles = read_binary_stl(envelope)
    surface = conefit.Surface.from_arrays(vertices, triangles)
    assert surface.path is None
    assert surface.triangles == conefit.Surface.open(envelope).triangles
    fit = conefit.fit(surface, tool)
    assert fit.input == "(in memory)"
    a, b = fit.report(), fitted.report()
    for key in ["coverage", "selected_coverage", "tolerance", "tool", "seeds"]:
        assert a[key] == b[key], key
    assert a["patches"] == b["patches"]
    assert a["surface"]["area"] == b["surface"]["area"]
    # The same surface as other dtypes and as lists.
    again = conefit.Surface.from_arrays(vertices.astype(np.float32).tolist(), triangles.astype(np.uint32))
    assert again.triangles == surface.triangles


def test_numpy_dtypes_and_shapes(surface, fitted):
    assert fitted.patches, "the exact envelope has patches"
    for p in fitted.patches:
        axis = p.axis
        assert isinstance(axis, np.ndarray)
        assert axis.dtype == np.float64 and axis.ndim == 2 and axis.shape[1] == 6 and axis.shape[0] >= 2
        assert axis.flags["C_CONTIGUOUS"]
        # |p - q| is the tool's length along the whole motion (a rigid motion, model units).
        lengths = np.linalg.norm(axis[:, 3:] - axis[:, :3], axis=1)
        assert np.allclose(lengths, TOOL["length"], rtol=1e-3)
        assert axis.tolist() == fitted.report()["patches"][p.id]["axis"]
    vertices, triangles = surface.mesh()
    assert vertices.dtype == np.float64 and vertices.shape == (vertices.shape[0], 3)
    assert triangles.dtype == np.int64 and triangles.shape == (surface.triangles, 3)
    assert triangles.min() >= 0 and triangles.max() < len(vertices)
    info = surface.info()
    assert info["triangles"] == surface.triangles
    bbox = np.array(info["bbox_max"]) - np.array(info["bbox_min"])
    assert bbox.max() == pytest.approx(surface.size)
    assert np.allclose(vertices.min(axis=0), info["bbox_min"]) and np.allclose(vertices.max(axis=0), info["bbox_max"])


@pytest.mark.parametrize(
    "vertices, triangles, message",
    [
        (np.zeros((3, 2)), [[0, 1, 2]], "vertices must have the shape"),
        (np.eye(3), [[0, 1]], "triangles must have the shape"),
        (np.eye(3), [[0.0, 1.0, 2.0]], "triangles must be an array of integers"),
        (np.eye(3), [[0, 1, 3]], "triangles[0] refers to vertex 3"),
        (np.eye(3), [[0, -1, 2]], "triangles[0] refers to vertex -1"),
        ([[0, 0, 0], [1, 0, np.nan], [0, 1, 0]], [[0, 1, 2]], "vertices[1] is not finite"),
        (np.array([["a", "b", "c"]] * 3), [[0, 1, 2]], "vertices must be an array of numbers"),
    ],
)
def test_bad_arrays_raise_value_error(vertices, triangles, message):
    with pytest.raises(ValueError) as e:
        conefit.Surface.from_arrays(vertices, triangles)
    assert message in str(e.value)


def test_a_bad_file_raises_read_error_naming_file_and_line(tmp_path):
    path = tmp_path / "bad.stl"
    path.write_text("solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 zero\n")
    with pytest.raises(conefit.ReadError) as e:
        conefit.Surface.open(path)
    assert e.value.path == str(path)
    assert e.value.line == 4
    assert str(e.value).startswith(f"{path}:4:")
    assert isinstance(e.value, conefit.Error)
    with pytest.raises(conefit.ReadError) as e:
        conefit.Surface.open(tmp_path / "missing.stl")
    assert e.value.line is None and "missing.stl" in str(e.value)


def test_bad_tools_and_arguments_raise_value_error(surface, tool):
    with pytest.raises(ValueError, match="length"):
        conefit.Tool(length=-1.0, slope=0.1, width=0.03)
    with pytest.raises(ValueError, match="slope"):
        conefit.Tool(length=0.2, slope=1.5, width=0.03)
    with pytest.raises(ValueError, match="apex"):
        conefit.Tool(length=0.2, slope=0.5, width=0.01)
    with pytest.raises(ValueError):
        conefit.Tool.from_radii(0.04, 0.02, 0.2)
    with pytest.raises(ValueError, match="shank"):
        conefit.Tool(length=0.2, slope=0.1, width=0.03, shank=(-1.0, 0.1))
    with pytest.raises(TypeError):
        conefit.Tool(length=0.2)
    with pytest.raises(ValueError, match="tolerance"):
        conefit.fit(surface, tool, tolerance=-1.0)
    # A tolerance larger than the part, a tool ten million times its size.
    with pytest.raises(ValueError, match="tolerance"):
        conefit.fit(surface, tool, tolerance=10.0)
    with pytest.raises(ValueError, match="length"):
        conefit.fit(surface, conefit.Tool(length=1e7, slope=0.1, width=1e6))
    with pytest.raises(ValueError, match="unknown parameter 'bogus'"):
        conefit.fit(surface, tool, params={"bogus": 1})
    with pytest.raises(ValueError, match="the parameter m must"):
        conefit.fit(surface, tool, params={"m": 1})
    with pytest.raises(ValueError, match="params"):
        conefit.fit(surface, tool, params={"m": "many"})
    with pytest.raises(ValueError, match="chord"):
        conefit.Surface.open(DATA / "bladex_propeller_blade_upper.iges", chord=-1.0)
    with pytest.raises(TypeError):
        conefit.fit(surface, tool, check=3.5)


def test_units_are_the_models_own_and_named(envelope, surface, fitted, tool):
    assert surface.units == "unknown" and fitted.report()["units"] == "unknown"
    inches = conefit.Surface.open(envelope, units="inch")
    assert inches.units == "inch"
    fit = conefit.fit(inches, tool)
    report = fit.report()
    assert report["units"] == "inch"
    # The numbers stay the model's: the same patches as without a unit.
    assert report["patches"] == fitted.report()["patches"]
    vertices, triangles = surface.mesh()
    assert conefit.Surface.from_arrays(vertices, triangles, units="mm").units == "mm"
    with pytest.raises(ValueError, match="mm, cm, m, inch, ft"):
        conefit.Surface.open(envelope, units="parsec")


def test_tool_from_radii_is_the_same_cone(tool):
    same = conefit.Tool.from_radii(tool.r1, tool.r2, tool.length)
    assert same.length == pytest.approx(tool.length)
    assert same.slope == pytest.approx(tool.slope)
    assert same.width == pytest.approx(tool.width)
    shanked = conefit.Tool(**TOOL, shank=(0.1, 0.3), holder=(0.2, 0.2))
    assert shanked.shank == (0.1, 0.3) and shanked.holder == (0.2, 0.2)


def test_the_gil_is_released_during_a_fit(surface, tool):
    done = {}

    def run():
        done["start"] = time.perf_counter()
        done["fit"] = conefit.fit(surface, tool)
        done["end"] = time.perf_counter()

    worker = threading.Thread(target=run)
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
        time.sleep(0.002)
    worker.join()
    during = [t for t in ticks if done["start"] < t < done["end"]]
    # A fit of about a second: with the GIL held this thread could not run at all until it returned.
    assert done["end"] - done["start"] > 0.2
    assert len(during) >= 20, f"{len(during)} ticks in {done['end'] - done['start']:.2f} s"
    assert done["fit"].selected_coverage > 0.9


def test_progress_is_reported_and_its_exceptions_raised(surface, tool):
    calls = []
    conefit.fit(surface, tool, progress=lambda stage, n, total: calls.append((stage, n, total)))
    stages = [c[0] for c in calls]
    assert "patches" in stages and "segmenting (VSA)" in stages
    assert all(isinstance(n, int) and isinstance(total, int) and n >= 0 for _, n, total in calls)

    def broken(stage, n, total):
        raise ZeroDivisionError("from the callback")

    with pytest.raises(ZeroDivisionError, match="from the callback"):
        conefit.fit(surface, tool, progress=broken)


def test_checking_off_and_extra_check_files(surface, tool, tmp_path):
    off = conefit.fit(surface, tool, check=False)
    assert off.patches and all(p.collision_free is None for p in off.patches)
    assert off.report()["check"]["enabled"] is False
    with pytest.raises(conefit.ReadError) as e:
        conefit.fit(surface, tool, check=[tmp_path / "nothing.stl"])
    assert "nothing.stl" in str(e.value)


def test_params_change_the_fit(surface, tool):
    defaults = conefit.default_params()
    assert defaults["m"] == 100 and defaults["n"] == 30 and len(defaults["mu"]) == 4
    fit = conefit.fit(surface, tool, params={"m": 60, "n": 20}, check=False)
    table1 = fit.report()["params"]["table1"]
    assert table1["m"] == 60 and table1["n"] == 20 and table1["n_vsa"] == defaults["n_vsa"]
    assert [p.id for p in fit.patches] == list(range(len(fit.patches)))


def test_normalized_units(surface, tool, fitted):
    size = surface.size
    scaled = conefit.Tool(length=tool.length / size, slope=tool.slope, width=tool.width / size)
    fit = conefit.fit(surface, scaled, normalized=True)
    assert fit.tool.length == pytest.approx(tool.length)
    assert fit.tolerance == pytest.approx(fitted.tolerance)
    assert fit.selected_coverage == pytest.approx(fitted.selected_coverage, abs=0.02)


def test_sweep_of_tools(surface, tool, tmp_path):
    long = conefit.Tool(length=1.5 * tool.length, slope=tool.slope, width=tool.width)
    result = conefit.sweep(surface, {"true": tool, "long": long})
    assert result.best == "true"
    assert result.plan[0][0] == "true"
    assert set(result.fits) == {"true", "long"}
    assert result.fits["long"].selected_coverage == 0.0
    assert result.fits["true"].selected_coverage == pytest.approx(result.plan_coverage)
    report = result.report()
    assert report["version"] == 1 and report["best"] == "true"
    assert [t["name"] for t in report["tools"]] == ["true", "long"]
    written = result.write(tmp_path / "sweep")
    assert (tmp_path / "sweep" / "sweep.json").exists() and (tmp_path / "sweep" / "sweep.html").exists()
    on_disk = json.loads((tmp_path / "sweep" / "sweep.json").read_text())
    assert on_disk["best"] == "true" and on_disk["plan"] == report["plan"]
    assert (tmp_path / "sweep" / "true" / "report.json").exists()
    assert str(tmp_path / "sweep" / "sweep.json") in written
    with pytest.raises(ValueError, match="no tool"):
        conefit.sweep(surface, {})
    with pytest.raises(TypeError):
        conefit.sweep(surface)


def test_sweep_of_a_catalogue_and_a_grid(surface, tool, tmp_path):
    csv = tmp_path / "tools.csv"
    csv.write_text(f"name,r1,r2,length\n# the true tool\ntrue,{tool.r1},{tool.r2},{tool.length}\n")
    result = conefit.sweep(surface, csv)
    assert result.best == "true" and result.fits["true"].selected_coverage > 0.9
    bad = tmp_path / "bad.csv"
    bad.write_text("name,r1,r2,length\n# a comment\ngood,0.01,0.02,0.2\nbroken,0.01,x,0.2\n")
    with pytest.raises(conefit.ReadError) as e:
        conefit.sweep(surface, bad)
    assert e.value.line == 4 and str(e.value).startswith(f"{bad}:4")
    grid = conefit.sweep(surface, grid=f"L={tool.length},c={tool.slope},w={tool.width * 0.9}:{tool.width}:2")
    report = grid.report()
    assert len(report["tools"]) == 2 and "grid" in report
