"""How a run ends (issue 12): any travel finishes, an unexpected error is a recorded failure, the
summary describes the state of the last frame, temperatures above melting are reported.

Tiny coarse cuts of the demo scene (tests/test_resume.py's ``coarse_scene``), seconds each.
"""

import json
import logging

import meshio
import numpy as np
import pytest

from pfem_skfem.cutting import CuttingRun, RunFailure, main, resume_run, run_scene
from pfem_skfem.cutting.run import driver as run_module
from pfem_skfem.io import VTKSeries, read_forces, read_frame

from conftest import coarse_scene, interrupted_run, validation_script


class _StepLog(CuttingRun):
    """Records the size of every step (s) and the step the integrator would take by default."""

    def _sample_force(self, s):
        self.steps_taken = getattr(self, "steps_taken", [])
        self.steps_taken.append((s.dt, self.integrator.step_size))
        super()._sample_force(s)


@pytest.mark.parametrize("travel", [0.005, 0.01, 0.013, 0.03])
def test_any_travel_finishes_with_no_short_last_step(tmp_path, travel):
    """The explicit last step lands on the travel without being shorter than dt/2 (a 1e-12 s last
    step after 1e-9 s ones stopped the reduced 10 m/s cut at 0.03 mm with "energy balance
    violated"): the cut completes, the last force sample is at the travel."""
    scene = coarse_scene("explicit", travel=travel, mesh={"spacing_fine_mm": 0.08, "h_min_mm": 0.02})
    run = _StepLog(scene, tmp_path / "cut", progress=False)
    summary = run.run()
    assert summary["status"] == "completed"
    assert summary["travel_mm"] == pytest.approx(travel, rel=1e-9)
    assert read_forces(tmp_path / "cut" / "forces.csv")["travel_mm"][-1] == pytest.approx(travel, rel=1e-9)
    h_last, dt_last = run.steps_taken[-1]
    assert 0.5 * dt_last * (1 - 1e-9) <= h_last <= dt_last * (1 + 1e-9)
    # every step but the last two is the mesh's step
    for h, dt in run.steps_taken[:-2]:
        assert h == pytest.approx(dt, rel=1e-9)


def test_the_reduced_cut_of_0_03_mm_finishes(tmp_path):
    """The case of the issue: the reduced 10 m/s explicit cut over 0.03 mm landed on its travel with
    a last step of 1.2e-12 s after 8.9e-10 s ones and stopped at step 2885 of 2886 with "energy
    balance violated ... 7.6 %" (the contact's velocity jump g/h of a 1e-3 h step); it completes."""
    scene = validation_script("reduced_cut").reduced_scene(0.03).replace(output={"plots": False})
    summary = run_scene(scene, tmp_path / "cut", scheme="explicit", progress=False)
    assert summary["status"] == "completed" and summary["steps"] == 2886
    assert summary["travel_mm"] == pytest.approx(0.03, rel=1e-9)


def _break_remesh(monkeypatch, after):
    """Make the ``after``-th remesh raise the material law's ValueError (as at rake −20°)."""
    real = run_module.remesh_state
    calls = {"n": 0}

    def remesh_state(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == after:
            raise ValueError("pressure 8.639e+18 MPa is beyond the range of kappa ln J / J")
        return real(*args, **kwargs)

    monkeypatch.setattr(run_module, "remesh_state", remesh_state)


def test_an_unexpected_exception_is_a_recorded_failure(tmp_path, monkeypatch):
    """Status ``failed`` with the cause, FAILED.txt, failure.vtu and a checkpoint of the last
    good state; the run raises RunFailure (not the ValueError of invalid input); it resumes."""
    _break_remesh(monkeypatch, after=3)
    out = tmp_path / "cut"
    with pytest.raises(RunFailure, match="unexpected ValueError.*kappa ln J") as err:
        run_scene(coarse_scene("implicit"), out, progress=False)
    assert isinstance(err.value.__cause__, ValueError)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"].startswith("failed: unexpected ValueError")
    assert "kappa ln J" in (out / "FAILED.txt").read_text()
    assert (out / "failure.vtu").is_file()
    ck = np.load(out / "checkpoint.npz")
    assert meshio.read(out / "failure.vtu").points.shape[0] == ck["x"].shape[0]
    assert summary["steps"] > 0 and summary["remeshes"] == 2
    monkeypatch.undo()
    resumed = resume_run(out, progress=False)
    assert resumed["status"] == "completed" and not (out / "FAILED.txt").exists()


def test_cli_exits_1_on_an_unexpected_exception(tmp_path, monkeypatch):
    _break_remesh(monkeypatch, after=2)
    scene = tmp_path / "s.toml"
    scene.write_text(coarse_scene("implicit", travel=0.01).to_toml())
    assert main(["run", str(scene), "--out", str(tmp_path / "o"), "--no-progress"]) == 1
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["status"].startswith("failed")


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_summary_describes_the_last_frame(tmp_path, scheme):
    """The last frame is the final state (no remesh on the last step): same time and particles as
    the summary; the summary's maxima cover every frame (the explicit one missed the final frame's
    679.5 K for 666.7 K)."""
    out = tmp_path / "cut"
    summary = run_scene(coarse_scene(scheme), out, progress=False)
    series = VTKSeries(out / "frames", name="frame")
    frames = [read_frame(out / "frames" / f.file) for f in series.frames]
    points, tri, _, _, _ = frames[-1]
    assert series.times[-1] == summary["time_s"]
    assert points.shape[0] == summary["particles_end"]
    assert tri.shape[0] == summary["elements_end"]
    for _, _, pd, cd, _ in frames:
        assert pd["temperature"].max() <= summary["max_temperature_K"]
        assert cd["von_mises"].max() <= summary["max_von_mises_MPa"]
        assert cd["eps_p_rate"].max() <= summary["max_strain_rate_1_s"]
    ck = np.load(out / "checkpoint.npz")
    np.testing.assert_array_equal(ck["x"], points)


def test_nodes_above_the_melt_temperature_are_reported(tmp_path, caplog):
    """A melt temperature below what the shear zone reaches (347 K in this cut, whose strength drops as T nears it): the summary
    counts the nodes above it and the travels, and the run warns once."""
    scene = coarse_scene("implicit", material={"T_melt_K": 330.0})
    out = tmp_path / "cut"
    with caplog.at_level(logging.WARNING, logger="pfem_skfem.cutting.run.driver"):
        summary = run_scene(scene, out, progress=False)
    melt = summary["above_melting"]
    counts = [(t, int((read_frame(out / "frames" / f.file)[2]["temperature"] > 330.0).sum()))
              for t, f in zip(VTKSeries(out / "frames", name="frame").times,
                              VTKSeries(out / "frames", name="frame").frames)]
    assert max(n for _, n in counts) > 0
    assert melt["T_melt_K"] == 330.0
    assert melt["nodes_max"] >= max(n for _, n in counts)
    assert melt["nodes_end"] == counts[-1][1]
    first_frame = min(t for t, n in counts if n) * scene.speed
    assert 0.0 < melt["first_travel_mm"] <= first_frame * (1 + 1e-9)
    assert melt["last_travel_mm"] == pytest.approx(summary["travel_mm"], rel=1e-9)
    assert f"{melt['nodes_max']} node(s) above the melt temperature 330 K" in melt["warning"]
    warnings = [r for r in caplog.records if "above the melt temperature" in r.getMessage()]
    assert len(warnings) == 1


def test_no_melting_no_warning(tmp_path):
    summary = run_scene(coarse_scene("implicit", travel=0.004), tmp_path / "cut", progress=False)
    assert summary["above_melting"]["nodes_max"] == 0 and summary["above_melting"]["warning"] is None


def _fill_the_disk(monkeypatch, after_mm, everything=True):
    """From the first frame past ``after_mm`` of travel on, writes fail with ENOSPC: the frames,
    and with ``everything`` also the force log, the checkpoint (leaving a half-written temporary,
    as a full disk does), the summary and every atomic write (the failure record)."""
    import errno

    from pfem_skfem import io as pio
    from pfem_skfem.cutting.run import checkpoint as ck_module

    full = {"on": False}

    def enospc(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")

    write_frame = VTKSeries.write

    def frame(self, state, triangles, *, travel, **kw):
        if travel > after_mm:
            full["on"] = True
        if full["on"]:
            enospc()
        return write_frame(self, state, triangles, travel=travel, **kw)

    monkeypatch.setattr(VTKSeries, "write", frame)
    if not everything:
        return
    savez, flush, atomic = ck_module.np.savez, pio.ForceLog.flush, pio.atomic_write_bytes
    summary = run_module.write_summary

    def half_savez(file, *a, **k):
        if full["on"]:
            with open(file, "wb") as f:
                f.write(b"PK\x03\x04 half a checkpoint")
            enospc()
        return savez(file, *a, **k)

    monkeypatch.setattr(ck_module.np, "savez", half_savez)
    monkeypatch.setattr(pio.ForceLog, "flush", lambda self: enospc() if full["on"] else flush(self))
    monkeypatch.setattr(pio, "atomic_write_bytes",
                        lambda *a, **k: enospc() if full["on"] else atomic(*a, **k))
    monkeypatch.setattr(run_module, "write_summary",
                        lambda *a, **k: enospc() if full["on"] else summary(*a, **k))


@pytest.fixture(scope="module")
def straight_explicit(tmp_path_factory):
    out = tmp_path_factory.mktemp("straight") / "cut"
    run_scene(coarse_scene("explicit", travel=0.012), out, progress=False)
    return out


@pytest.mark.parametrize("everything", [True, False], ids=["disk_full", "frames_fail"])
def test_an_io_failure_resumes_bit_identically_from_the_last_checkpoint(tmp_path, monkeypatch,
                                                                        straight_explicit, everything):
    """An I/O error is the disk's, not the physics': the run stops with the OSError (exit 3 at the
    command line), leaves no temporary checkpoint, records the failure as kind "io" where the disk
    still takes the record, and once the disk is back a resume continues from the last checkpoint
    as it is (no remesh first): forces and final state equal the uninterrupted run's bit for bit."""
    from pfem_skfem.cutting.run import read_failure

    out = tmp_path / "cut"
    _fill_the_disk(monkeypatch, after_mm=0.007, everything=everything)
    with pytest.raises(OSError, match="No space left"):
        run_scene(coarse_scene("explicit", travel=0.012), out, progress=False)
    assert not (out / "checkpoint.tmp.npz").exists()
    record = read_failure(out)
    if everything:
        # nothing could be written: no record, and the summary is the last checkpoint's
        assert record is None
        assert json.loads((out / "summary.json").read_text())["status"] == "running"
    else:
        assert record[0] == "io" and "No space left" in record[1]
        assert json.loads((out / "summary.json").read_text())["status"].startswith("failed: I/O error")
    monkeypatch.undo()                                    # space is freed
    resumed = resume_run(out, progress=False)
    straight = json.loads((straight_explicit / "summary.json").read_text())
    assert resumed["status"] == "completed" and read_failure(out) is None
    assert (resumed["steps"], resumed["remeshes"]) == (straight["steps"], straight["remeshes"])
    a, b = read_forces(straight_explicit / "forces.csv"), read_forces(out / "forces.csv")
    for column in ("travel_mm", "Fc_N_per_mm", "Ff_N_per_mm", "Fc_filtered_N_per_mm"):
        np.testing.assert_array_equal(b[column], a[column])
    with np.load(straight_explicit / "checkpoint.npz") as ca, np.load(out / "checkpoint.npz") as cb:
        np.testing.assert_array_equal(cb["x"], ca["x"])


def test_cli_exits_3_on_an_io_error_during_the_run(tmp_path, monkeypatch, capsys):
    _fill_the_disk(monkeypatch, after_mm=0.003, everything=False)
    scene = tmp_path / "s.toml"
    scene.write_text(coarse_scene("explicit", travel=0.006).to_toml())
    assert main(["run", str(scene), "--out", str(tmp_path / "o"), "--no-progress"]) == 3
    err = capsys.readouterr().err
    assert "I/O error" in err and "No space left" in err and "Traceback" not in err


def test_sigterm_is_an_interrupt_with_a_resumable_checkpoint(tmp_path):
    """`kill` (SIGTERM, a batch system's stop) during a run: status interrupted, exit 143, the
    last resume point checkpointed; the resume then finishes the cut as the uninterrupted run."""
    import os
    import signal
    import subprocess
    import sys
    import time

    scene = tmp_path / "s.toml"
    scene.write_text(coarse_scene("explicit", travel=0.04).to_toml())
    out = tmp_path / "o"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "pfem_skfem", "run", str(scene), "--out", str(out),
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)
    try:
        deadline = time.monotonic() + 120
        # terminated once it has taken steps past its first remesh (forces logged, not finished)
        while time.monotonic() < deadline and proc.poll() is None:
            forces = out / "forces.csv"
            if forces.is_file() and len(forces.read_text().splitlines()) > 4:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before it could be terminated"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 143, err
    assert "terminated (SIGTERM)" in err and "Traceback" not in err
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    resumed = resume_run(out, progress=False)
    straight = run_scene(coarse_scene("explicit", travel=0.04), tmp_path / "straight", progress=False)
    assert resumed["status"] == "completed"
    assert (resumed["steps"], resumed["remeshes"]) == (straight["steps"], straight["remeshes"])
    np.testing.assert_array_equal(read_forces(out / "forces.csv")["Fc_N_per_mm"],
                                  read_forces(tmp_path / "straight" / "forces.csv")["Fc_N_per_mm"])


def test_an_implicit_run_falls_back_to_the_explicit_scheme_and_agrees_with_it(tmp_path, monkeypatch):
    """The paper's Sect. 8: where the implicit Newton fails (injected here from 0.01 mm of travel
    on: every implicit step then raises the Newton failure), `[scheme] fallback = "explicit"`
    goes on explicitly from the last good state on the same mesh. Without it the run stops; with
    it the summary says where and why, and the steady F_c (window 0.018-0.03 mm, all explicit
    but on the state the implicit third of the cut left) is within 2 % of a purely explicit run's."""
    from pfem_skfem.integrators import ImplicitIntegrator, NumericalFailure

    travel, fail_from = 0.03, 0.01
    advance = ImplicitIntegrator.advance

    def failing(self, s, h):
        if 1000.0 * 10.0 * s.t > fail_from:          # 10 m/s: travel (mm) = 1e4 t (s)
            raise NumericalFailure("Newton failed (injected)", kind="newton", step=s.step + 1,
                                   time=s.t + h, last_good=s)
        return advance(self, s, h)

    monkeypatch.setattr(ImplicitIntegrator, "advance", failing)
    with pytest.raises(RunFailure, match="injected"):
        run_scene(coarse_scene("implicit", travel=travel), tmp_path / "stops", progress=False)
    fell = run_scene(coarse_scene("implicit", travel=travel).replace(scheme={"fallback": "explicit"}),
                     tmp_path / "falls", progress=False)
    explicit = run_scene(coarse_scene("explicit", travel=travel), tmp_path / "explicit", progress=False)
    assert fell["status"] == "completed" and fell["scheme"] == "explicit"
    (change,) = fell["scheme_changes"]
    assert (change["from"], change["to"]) == ("implicit", "explicit") and "injected" in change["why"]
    assert change["at_travel_mm"] == pytest.approx(fail_from, abs=1.5e-3)   # within a rescue's reach
    # the force log says it too: each row names the scheme that made it
    log = read_forces(tmp_path / "falls" / "forces.csv")
    before = log["travel_mm"] <= change["at_travel_mm"] * (1 + 1e-9)
    assert set(log["scheme"][before]) == {"implicit"} and set(log["scheme"][~before]) == {"explicit"}
    assert before.sum() >= 3 and (~before).sum() >= 3
    fc, fc_explicit = fell["steady"]["Fc_N_per_mm"], explicit["steady"]["Fc_N_per_mm"]
    assert fc != fc_explicit                              # the implicit part left its trace
    assert abs(fc / fc_explicit - 1.0) < 0.02, (fc, fc_explicit)


def test_resume_can_switch_the_scheme_at_a_checkpoint(tmp_path):
    """`resume RUN --scheme explicit` on an interrupted implicit run: it goes on explicitly from
    the checkpoint, and the summary records the switch."""
    out = interrupted_run(tmp_path / "cut", coarse_scene("implicit", travel=0.012))
    assert main(["resume", str(out), "--scheme", "explicit", "--no-progress"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["scheme"] == "explicit"
    (change,) = summary["scheme_changes"]
    assert (change["from"], change["to"], change["why"]) == ("implicit", "explicit", "resume --scheme")
    assert 0.0 < change["at_travel_mm"] <= 0.005       # at the checkpoint, not at the start
