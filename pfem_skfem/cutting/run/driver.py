"""The orthogonal-cutting run: the PFEM loop of integrator steps, remeshing, output, checkpoints.

This is the driver of docs/physics.md §7–8 (paper Sect. 4 steps 1–6): it owns the cadences (remesh every
``remesh.every_mm`` of tool travel or earlier on a degraded element, force samples, VTK frames,
checkpoints) and the failure handling; the physics stays in the integrators, one per mesh, built
by :mod:`.setup`. The tool starts with its rake face ``cut.start_gap_mm`` to the right of the
workpiece and moves in −x at V.

A run writes into its output folder: ``scene.toml`` (the scene it ran), ``forces.csv``, a VTK
series (``frames/frame_*.vtu`` + ``frames/frame.pvd``), ``checkpoint.npz`` (resumable, :mod:`.checkpoint`),
``summary.json`` (:mod:`.metrics`), and PNG plots. A run that goes numerically wrong, or stops on
any other exception after its start, raises :class:`RunFailure` after writing the last good state
(``failure.vtu`` + checkpoint), ``FAILED.txt`` and a summary whose ``status`` names the cause.

A new run refuses an output folder that already holds one unless ``overwrite``, and clears only
a folder a run made that holds nothing but a run's files (:func:`~.folder.prepare_run_folder`);
a run holds the folder's lock (:class:`~.folder.RunFolderLock`) from its construction to the end
of :meth:`CuttingRun.run` (or :meth:`CuttingRun.close`). A resumed run equals the uninterrupted one (forces raw
and filtered, frames, summary but its wall times): it continues from a *resume point*, a state
right after a remesh (or the start), where every mesh object is built afresh anyway. Regular
checkpoints are taken there; Ctrl-C writes the last resume point, not the state of the moment
(an explicit step's stable step, energy balance and contact history belong to the mesh they
were built on and are not in a checkpoint).
"""

from __future__ import annotations

import contextlib
import copy
import logging
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

from ...io import ForceLog, VTKSeries, frame_fields, plot_fields, plot_forces, write_summary, write_vtu
from ...contact import tool_forces
from ...fem import State
from ...integrators import CarriedIncrement, NumericalFailure
from ...pfem import RemeshCadence
from . import checkpoint
from . import inertia_guard
from . import metrics
from . import setup
from .folder import (RunFolderError, RunFolderLock, lock_run_folder, lost_outputs, prepare_run_folder,
                     write_failure)
from .contact_checks import check_self_contact, check_tool_penetration
from .remeshing import remesh_state
from ..scene import Scene
from ..scene import check_formulation

__all__ = ["CuttingRun", "RunFailure", "RunFolderError", "RunTerminated"]

log = logging.getLogger("pfem_skfem.cutting.run.driver")


class RunFailure(RuntimeError):
    """The run stopped on a numerical failure or an unexpected error after its start; the last good
    state, ``FAILED.txt`` and a ``failed`` summary are on disk."""


class RunTerminated(KeyboardInterrupt):
    """SIGTERM during a run (a batch system's stop, ``kill``): handled as Ctrl-C, i.e. the last
    resume point is checkpointed and the summary says ``interrupted``; the CLI exits 143."""


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM raises :class:`RunTerminated` in the run (main thread only: a signal handler
    cannot be set elsewhere, e.g. in a dask worker's thread); the previous handler comes back."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def terminated(signum, _frame):
        raise RunTerminated(f"terminated by signal {signum} (SIGTERM)")

    previous = signal.signal(signal.SIGTERM, terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class CuttingRun:
    """One orthogonal-cutting simulation of a :class:`~pfem_skfem.cutting.scene.loader.Scene`.

    Building it builds the workpiece (particles, mesh), the tool, the contact and the integrator
    and locks ``out_dir``; :meth:`run` steps to the scene's tool travel. Units are the core's: mm,
    s, N, MPa, K; forces per mm of thickness (N/mm).

    Parameters
    ----------
    scene : Scene
        The validated scene.
    out_dir : str or Path
        Output folder (created): ``scene.toml``, ``forces.csv``, ``frames/``, ``checkpoint.npz``,
        ``summary.json``.
    scheme : {None, "explicit", "implicit"}, optional
        Override the scene's ``[scheme] name``; None keeps it.
    progress : bool, optional
        Show a tqdm progress bar.
    overwrite : bool, optional
        Clear an output folder that already holds a run (only a run's own files, in a folder a
        run made); without it such a folder is refused with :class:`RunFolderError`, as is a
        folder another process is writing.

    Other Parameters
    ----------------
    _resume : dict, optional
        Internal, for :func:`~pfem_skfem.cutting.run.launch.resume_run`: the checkpoint the run
        continues from (the folder is then not prepared anew).
    _lock : RunFolderLock, optional
        Internal, for ``resume_run``: the folder lock it already holds.

    Attributes
    ----------
    scene : Scene
        The scene that runs (with ``scheme`` applied).
    out : Path
        The output folder.
    scheme : str
        The scheme now running (``"explicit"`` or ``"implicit"``; a fallback may change it).
    state : State
        The current state: positions ``state.x`` (mm), velocities (mm/s), temperature (K), …
    triangles : ndarray, shape (m, 3)
        The current mesh.
    tool0 : Tool
        The tool at t = 0; ``tool0.position(t)`` is the tool at time t (s).
    travel : float
        Tool travel so far, mm.

    Raises
    ------
    ValueError
        For a ``scheme`` other than the two.
    SceneError
        If the scene cannot run with the scheme (an element or mass scaling the scheme lacks).
    RunFolderError
        If ``out_dir`` holds a run and not ``overwrite``, or another process writes it.
    """

    def __init__(self, scene: Scene, out_dir: str | Path, *, scheme: str | None = None,
                 progress: bool = True, overwrite: bool = False, _resume: dict | None = None,
                 _lock: RunFolderLock | None = None):
        if scheme is not None:
            if scheme not in ("explicit", "implicit"):
                raise ValueError(f"scheme must be 'explicit' or 'implicit', got {scheme!r}")
            if scheme != scene.scheme.name:
                # a new validated scene (the caller's is immutable): refuses what the scheme lacks
                scene = scene.replace(scheme={"name": scheme})
        check_formulation(scene, scene.scheme.name)
        self.scene = scene
        self.out = Path(out_dir)
        if _resume is None:
            self._lock = prepare_run_folder(self.out, overwrite)
        else:
            self._lock = _lock if _lock is not None else lock_run_folder(self.out, "resume")
        try:
            self._start(scene, progress, _resume)
        except BaseException:
            self.close()
            raise

    def _start(self, scene: Scene, progress: bool, _resume: dict | None):
        """Everything of the construction after the folder is locked."""
        self.progress = progress
        self._rescued = False
        self._last_force = (0.0, 0.0)
        self._resume_point: dict | None = None   # see _snapshot
        self._predictor: dict | None = None      # the increment carried over the last remesh
        self._melt_nodes, self._melt_warned = 0, False
        self.scheme = scene.scheme.name
        self.V = scene.derived.speed
        self.travel_total = scene.cut.travel_mm
        self.cadence = RemeshCadence(travel=scene.remesh.every_mm, min_quality=scene.remesh.min_quality)
        # everything the scene means for the physics of the run, built in one place
        self.setup = setup.RunSetup(scene)
        self.material, self.tool0 = self.setup.material, self.setup.tool0
        self.contact, self.remesh_options = self.setup.contact, self.setup.remesh_options
        if _resume is None:
            self.state, self.triangles, self.segments = self.setup.initial_cloud()
            self.x0 = self.state.x.copy()  # original particle positions (chip detection, output)
            self.c = checkpoint.Counters(particles_start=self.state.x.shape[0], force_rows=0)
            (self.out / "scene.toml").write_text(scene.to_toml())
        else:
            self.state, self.x0, self.triangles, self.segments, self.c, meta = checkpoint.restore(_resume)
            self._predictor = checkpoint.restore_predictor(_resume)
            self.cadence.advance(meta["cadence_travel"])
            if meta.get("cadence_min_quality") is not None:
                # lowered at each remesh to the new mesh's own quality (see remesh)
                self.cadence.min_quality = meta["cadence_min_quality"]
        self._build_mesh_objects()
        self._seed_predictor()
        resume, t_resume = _resume is not None, None if _resume is None else self.state.t
        if resume:
            problem = lost_outputs(self.out, self.c, t_resume)
            if problem:
                raise RunFolderError(
                    f"cannot resume {str(self.out)!r}: {problem}. The files a resume appends to "
                    f"were deleted or cut short since the checkpoint, so the run cannot continue "
                    f"them; start it again (--overwrite)")
        self.frames = VTKSeries(self.out / "frames", name="frame", resume=resume, truncate_after=t_resume)
        if resume:
            # frames written after the resume point are no longer listed: remove their files too
            listed = {f.file for f in self.frames.frames}
            for path in (self.out / "frames").glob("frame_*.vtu"):
                if path.name not in listed:
                    path.unlink()
        every = scene.output.force_every_mm
        self.forces = ForceLog(self.out / "forces.csv", speed=self.V, dt=every / self.V,
                                  wavelength=max(scene.output.filter_wavelength_mm, 2.5 * every),
                                  resume=resume, truncate_after=t_resume,
                                  filter_state=None if _resume is None else _resume.get("filter_zi"),
                                  scheme=self.scheme)

    def _build_mesh_objects(self):
        """Problem, boundary conditions, contact candidates and integrator of the current mesh."""
        m = self.setup.mesh_objects(self.state, self.triangles, self.segments, self.c.wall,
                                    self.c.tool_work_mJ)
        self.problem, self.boundary, self.integrator, self.stable = (
            m.problem, m.boundary, m.integrator, m.stable)
        self.added_mass_start = None
        if m.added_mass is not None:
            # variable mass scaling: what this mesh added and where, the largest share so far, and
            # the start (t, v, Δm per node) the guard's mean added inertia is taken from
            self.c.added_mass = m.added_mass
            self.c.added_mass_peak_fraction = max(self.c.added_mass_peak_fraction,
                                                  m.added_mass["added_fraction"])
            self.added_mass_start = (self.state.t, self.state.v.copy(), self.integrator.added_mass)

    @property
    def travel(self) -> float:
        """Tool travel so far (mm)."""
        return self.V * self.state.t

    # ------------------------------------------------------------------ the loop
    def run(self) -> dict:
        """Run to the scene's tool travel (or resume to it); return the summary.

        Returns
        -------
        dict
            The summary, also written as ``summary.json``: ``status``, travel (mm), steps,
            remeshes, particle counts, wall time (s), the steady forces
            ``steady.Fc_N_per_mm`` / ``steady.Ff_N_per_mm`` (N/mm), field maxima (MPa, K, 1/s),
            the chip and a ``units`` block.

        Raises
        ------
        RunFailure
            On a numerical failure or an unexpected error after the start, once the last good
            state (``failure.vtu``, ``checkpoint.npz``), ``FAILED.txt`` and a ``failed`` summary
            are written.
        KeyboardInterrupt
            On Ctrl-C or SIGTERM (:class:`RunTerminated`), once the last resume point is
            checkpointed and the summary says ``interrupted``.
        OSError
            When the disk fails (full, folder gone); the record says ``io`` and a resume
            continues from the last checkpoint.
        """
        # BLAS/OpenMP pinned to one thread for the run. OpenBLAS threads the norms and
        # products above ~10k entries; on a loaded 2-core machine those threads stall (implicit
        # step 1,335 ms → 493 ms pinned). threadpoolctl absent: the environment's setting stays.
        try:
            with _one_blas_thread(), _sigterm_as_interrupt():
                return self._run()
        finally:
            self.close()

    def close(self) -> None:
        """Release the run folder's lock (done by :meth:`run` when it returns or raises; for a run
        driven step by step, call it when done)."""
        lock = getattr(self, "_lock", None)
        if lock is not None:
            lock.release()

    def _run(self) -> dict:
        from tqdm import tqdm

        status = "completed"
        self._wall_mark, self._cpu_mark = time.perf_counter(), time.process_time()
        # a terminal gets a live bar; a log file (no tty) a line every 30 s, not every 0.1 s
        bar = tqdm(total=self.travel_total, initial=self.travel, unit="mm", disable=not self.progress,
                   mininterval=0.2 if sys.stderr.isatty() else 30.0,
                   bar_format="{l_bar}{bar}| {n:.4f}/{total:.3f} mm [{elapsed}<{remaining}{postfix}]")
        try:
            if self.c.frames == 0:
                self._frame()
            # the start (or the restored state) is the first resume point; a new run checkpoints
            # it, so that even a run killed before its first regular checkpoint can be resumed
            self._snapshot()
            if self.c.step == 0:
                self._checkpoint()
            last_post = 0.0
            while self.travel < self.travel_total * (1 - 1e-12):
                self.step()
                # a travel past the end by round-off would make tqdm warn ("clamping frac")
                bar.update(min(self.travel, self.travel_total) - bar.n)
                if time.perf_counter() - last_post > 0.5:
                    # the last force sample (the state right after a remesh carries no contact force)
                    post = {"step": self.c.step, "particles": self.state.x.shape[0],
                            "Fc": f"{self._last_force[0]:.1f} N/mm"}
                    if self._melt_nodes:
                        post["T>T_melt"] = f"{self._melt_nodes} nodes"
                    bar.set_postfix(post)
                    last_post = time.perf_counter()
            # the final state: its last force sample (the mean over a last interval shorter than
            # force_every_mm, so forces.csv reaches the travel), frame (unless the last step wrote
            # one), maxima and checkpoint, all before the summary, which then describes the same
            # state as the last frame
            if self.c.force_acc[2] > 0.0:
                self._log_force_sample(self.state)
            if not self.frames.frames or self.frames.frames[-1].time < self.state.t:
                self._frame()
            self._track(self.state)
            self._checkpoint()
        except NumericalFailure as err:
            status = f"failed: {err}"
            self._write_failure(err.last_good or self.state, "numerical", str(err))
            raise RunFailure(str(err)) from err
        except KeyboardInterrupt:
            status = "interrupted"
            self._checkpoint(self._resume_point)
            raise
        except OSError as err:
            # the disk, not the physics (a full disk, a folder gone): the state is sound, so the
            # record says "io" and a resume continues exactly from the last resume point, which
            # is checkpointed if the disk still takes it (else the last checkpoint stands)
            status = f"failed: I/O error at step {self.c.step} ({self.travel:.4g} mm of travel): {err}"
            self._write_io_failure(status[len("failed: "):])
            raise
        except Exception as err:
            # any other error after the start (e.g. a ValueError of the material law in a rescue
            # remesh) is a failure of this run, not invalid input: same record as a numerical one
            cause = (f"unexpected {type(err).__name__} at step {self.c.step} "
                     f"({self.travel:.4g} mm of travel): {err}")
            status = f"failed: {cause}"
            self._write_failure(self.state, "unexpected", cause)
            raise RunFailure(cause) from err
        finally:
            bar.close()
            self._account_total()
            try:
                self.forces.flush()
                try:
                    summary = metrics.summary(self, status)
                except Exception as err:  # a broken state must not hide the status of the run
                    summary = {"status": status, "summary_error": f"{type(err).__name__}: {err}"}
                write_summary(self.out / "summary.json", summary)
            except OSError as err:
                if status != "completed":
                    # the run's own error is on its way out: this one is only logged
                    log.error("could not write the summary of the run: %s", err)
                else:
                    # a finished cut whose results cannot be written has not completed
                    self._write_io_failure(f"I/O error writing the run's results: {err}")
                    raise
        if self.scene.output.plots:
            self._plots()
        return summary

    def step(self):
        """One step, and the cadences after it. A step that inverts an element or whose Newton
        fails on a mesh that has already aged is retried once on a fresh mesh of the last good
        state (a PFEM mesh is disposable: remeshing is the cure for a tangled one); a failure on a
        fresh mesh stops the run, unless an implicit run may fall back to the explicit scheme
        (``[scheme] fallback``), which then goes on from the last good state."""
        try:
            self._advance_or_rescue()
        except NumericalFailure as err:
            if not self._may_fall_back(err):
                raise
            self.switch_scheme("explicit", f"fallback: {err}", state=err.last_good or self.state)
            self._advance()
        self._after_step()

    #: failures a change of scheme cannot cure: a physical stop, or the state of the cut itself
    _NO_FALLBACK = ("contact", "self_contact", "inertia", "remesh")

    def _may_fall_back(self, err: NumericalFailure) -> bool:
        return (self.scheme == "implicit" and self.scene.scheme.fallback == "explicit"
                and err.kind not in self._NO_FALLBACK)

    def switch_scheme(self, scheme: str, why: str, *, state: State | None = None) -> None:
        """Go on with ``scheme`` from ``state`` (default: the current one) on the current mesh:
        the integrator, its contact and step are built anew for the other scheme, nothing else
        changes. Recorded in :attr:`Counters.scheme_changes` (the summary's ``scheme_changes``),
        the checkpoint's scheme and the log."""
        if scheme not in ("explicit", "implicit"):
            raise ValueError(f"scheme must be 'explicit' or 'implicit', got {scheme!r}")
        if scheme == self.scheme:
            return
        scene = self.scene.replace(scheme={"name": scheme})   # refuses what the scheme lacks
        if state is not None:
            self.state = state
        log.warning("%s at %.4g mm of travel (step %d): %s -> %s", why, self.travel, self.c.step,
                    self.scheme, scheme)
        self.c.scheme_changes.append({"at_travel_mm": self.travel, "at_step": self.c.step,
                                      "from": self.scheme, "to": scheme, "why": why})
        self.scene, self.scheme = scene, scheme
        self.forces.scheme = scheme           # the force log's rows say which scheme made them
        self.setup = setup.RunSetup(scene)
        self.contact = self.setup.contact
        self._predictor = None
        self._rescued = False
        self._build_mesh_objects()

    def _advance_or_rescue(self):
        """:meth:`_advance`, retried once on a fresh mesh where the failure is a tangled mesh."""
        try:
            self._advance()
        except NumericalFailure as err:
            # tangling (inverted element, failed Newton) is cured by a fresh mesh; an energy-balance
            # violation or a NaN means an unstable step, which a new mesh would only hide
            tangled = err.kind in ("inversion", "newton")
            # a scheme may allow one rescue per remesh interval only (an unstable explicit step
            # inverts elements on every new mesh); else a rescue whenever the failing mesh has
            # made progress (a failure on a fresh mesh stops the run, so this cannot loop)
            once_only = not self.integrator.repeat_rescue and self._rescued
            if self.c.travel_since_remesh <= 0.0 or not tangled or once_only:
                raise
            log.info("step %d failed on a mesh %.2e mm old (%s): remeshing and retrying",
                     self.c.step + 1, self.c.travel_since_remesh, err)
            self.c.rescue_remeshes += 1
            self.remesh()
            self._rescued = True
            self._advance()

    def _advance(self):
        """Advance the integrator by one step of its own (:meth:`_interval`; it may return
        several states: a cut implicit step, the last interval of the cut), sample the forces of
        each state it returns."""
        s0 = self.state
        tic, contact_before = time.perf_counter(), self.c.wall["contact"]
        new_states = self.integrator.advance(s0, self._interval())
        self.c.wall["solve"] += time.perf_counter() - tic - (self.c.wall["contact"] - contact_before)
        for s in new_states:
            self.c.step += 1
            if s.newton_iterations:          # a Newton step (explicit states carry none)
                self.c.newton_iterations += s.newton_iterations
                self.c.thermal_iterations += s.thermal_iterations
                self.c.implicit_steps += 1
            self._sample_force(s)
        self.state = new_states[-1]
        dx = self.V * (self.state.t - s0.t)
        self.c.travel_since_remesh += dx
        self.cadence.advance(dx)

    def _interval(self) -> float:
        """The interval (s) the next :meth:`_advance` asks the integrator to cover: its own step
        (:attr:`~pfem_skfem.integrators.TimeIntegrator.step_size`), or, once less than two steps
        remain, the rest of the cut whole, which the integrator covers in equal steps (a last
        step that is a sliver of the others would shock the explicit contact; see
        :meth:`pfem_skfem.integrators.ExplicitIntegrator.advance`). The factor 1 + 1e-12 lands the
        last state on the travel despite round-off."""
        remaining = (self.travel_total - self.travel) / self.V
        dt = self.integrator.step_size
        return remaining * (1 + 1e-12) if remaining < 2.0 * dt else dt

    def _after_step(self):
        """Frames, remeshing and checkpoints when due."""
        tic, remesh_before, remeshes_before = time.perf_counter(), self.c.wall["remesh"], self.c.remeshes
        if self.travel >= self.c.next_frame - 1e-12:
            self._frame()
        # element quality costs a pass over all elements: judged as often as the scheme asks
        check_quality = self.c.step % self.integrator.quality_check_every == 0
        # no remesh on the last step: the final state is the one of the last frame and the summary
        finished = self.travel >= self.travel_total * (1 - 1e-12)
        if not finished and self.cadence.due(*((self.state.x.T, self.triangles.T) if check_quality else ())):
            self.remesh()
        if self.c.remeshes > remeshes_before:
            self._rescued = False
            # right after a remesh every mesh object (integrator, stable step, factorizations) is
            # built afresh: a resume point, where checkpoints are taken, so a resumed run
            # continues exactly as the uninterrupted one would have (tests/test_resume.py)
            due = self.travel >= self.c.next_checkpoint - 1e-12
            if due:
                self.c.next_checkpoint = self.travel + self.scene.output.checkpoint_every_mm
            self._snapshot()
            if due:
                self._checkpoint()
        self.c.wall["output"] += time.perf_counter() - tic - (self.c.wall["remesh"] - remesh_before)

    def _sample_force(self, s: State):
        """Add the step's tool forces to the tool work and to the force sample being averaged."""
        Fc, Ff = tool_forces(s.contact_force)
        # work of the tool on the workpiece, N·mm = mJ per mm of thickness (it moves along −x)
        self.c.tool_work_mJ += Fc * self.V * s.dt
        acc = self.c.force_acc
        acc[0] += Fc * s.dt
        acc[1] += Ff * s.dt
        acc[2] += s.dt
        if self.V * s.t >= self.c.next_force - 1e-12 and acc[2] > 0:
            self._log_force_sample(s)

    def _log_force_sample(self, s: State):
        """Log the mean force over the steps since the last sample (at the time of ``s``)."""
        acc, travel = self.c.force_acc, self.V * s.t
        self._last_force = (acc[0] / acc[2], acc[1] / acc[2])
        self.forces.log(s.t, travel, *self._last_force)
        self.c.force_rows = self.forces.rows
        self.c.force_acc = [0.0, 0.0, 0.0]
        self.c.next_force = travel + self.scene.output.force_every_mm

    # ------------------------------------------------------------------ remeshing
    def remesh(self):
        """Remesh the current state now (the checks at every remesh first: a particle lost through
        the tool, self-contact), carrying the implicit predictor's increment to the new mesh."""
        tic = time.perf_counter()
        s = self.state
        self._track(s)
        h_min = self.scene.derived.h_min
        self.c.max_penetration = max(self.c.max_penetration,
                                     check_tool_penetration(self.tool0.position(s.t), s, h_min))
        if not self.scene.physics.self_contact:
            check_self_contact(s, self.segments, h_min, self.V * s.t)
        # the implicit predictor's last increment goes on per particle to the next mesh (a fresh
        # mesh otherwise starts Newton from zero: 1-2 more iterations every 5 steps)
        last = self.integrator.carried_increment(s)
        carry = {} if last is None else {"predictor_du": last.du}
        if last is not None and last.dp is not None:
            carry["predictor_dp"] = last.dp
        self.state, self.x0, self.triangles, self.segments, rec, carried = remesh_state(
            s, self.x0, self.triangles, self.segments, self.tool0.position(s.t), self.remesh_options,
            mixed=self.scene.scheme.formulation in ("mixed", "nodal_pressure"),
            kappa=self.material.kappa, extra_nodal=carry)
        self._predictor = None if last is None else {
            "t": self.state.t, "step": self.state.step, "h": last.h, "du": carried["predictor_du"],
            "dp": carried.get("predictor_dp")}
        c = self.c
        c.remeshes += 1
        c.inserted += rec.n_inserted
        c.removed += rec.n_removed_interior + rec.n_removed_boundary
        # the area the boundary enclosed inside the tool was never material: it is reported on its
        # own, and the balance of the remesh proper starts after it has been cut off
        c.boundary_splits += rec.n_boundary_split
        c.tool_overlap_removed_mm2 += rec.obstacle_area_removed
        c.max_rel_area_change = max(c.max_rel_area_change, abs(rec.rel_area_change))
        self.cadence.reset()
        c.travel_since_remesh = 0.0
        # the quality trigger fires on elements that degraded since this remesh: a constrained
        # Delaunay mesh keeps the boundary, so a poor boundary element may be the best available
        # and must not trigger a remesh every step
        q = self.scene.remesh.min_quality
        self.cadence.min_quality = min(q, 0.5 * rec.min_quality) if np.isfinite(rec.min_quality) else q
        self._build_mesh_objects()
        self._seed_predictor()
        c.wall["remesh"] += time.perf_counter() - tic

    def _carried_predictor(self) -> dict | None:
        """The increment carried over the last remesh (:attr:`_predictor`) if it ends at the
        present state (it belongs to the state right after that remesh), else None."""
        pr = self._predictor
        if pr is None or pr["t"] != self.state.t or pr["step"] != self.state.step:
            return None
        return pr

    def _seed_predictor(self):
        """Hand the carried increment to the integrator of the present mesh (a scheme without a
        predictor ignores it)."""
        pr = self._carried_predictor()
        if pr is not None:
            self.integrator.seed_increment(self.state, CarriedIncrement(pr["h"], pr["du"], pr["dp"]))

    # ------------------------------------------------------------------ output
    def _track(self, s: State):
        """Field maxima and nodes above the melt temperature of ``s`` (warned once, and shown on
        the progress line while there are any)."""
        travel = self.V * s.t
        self._melt_nodes = metrics.track_maxima(self.c, s, T_melt=self.material.T_melt, travel=travel)
        inertia_guard.check(self, s)   # chip kinetic / internal energy; stops a mass-scaled run
        if self._melt_nodes and not self._melt_warned:
            self._melt_warned = True
            log.warning("%d node(s) above the melt temperature %g K at %.4g mm of travel (max %.0f K):"
                        " the Johnson-Cook strength is zero there", self._melt_nodes,
                        self.material.T_melt, travel, float(s.T.max()))

    def _frame(self):
        self._track(self.state)
        self.frames.write(self.state, self.triangles, travel=self.travel,
                          tool=self.tool0.position(self.state.t))
        self.c.frames += 1
        self.c.next_frame = self.travel + self.scene.output.frame_every_mm

    def _write_io_failure(self, message: str):
        """The record of an I/O failure, and the last resume point as the checkpoint where the
        disk still takes them (a full disk keeps the last checkpoint, written atomically)."""
        write_failure(self.out, "io", message)
        try:
            self._checkpoint(self._resume_point)
        except OSError as err:
            log.error("the last resume point could not be checkpointed (%s): the run resumes "
                      "from its last checkpoint", err)

    def _write_failure(self, s: State, kind: str, message: str):
        """Write the last good state (always on the current mesh: a failed remesh raises before
        the mesh is replaced) as ``failure.vtu`` and as the checkpoint, and the cause."""
        self.state = s
        write_failure(self.out, kind, message)
        try:
            pd, cd = frame_fields(s, self.triangles)
            write_vtu(self.out / "failure.vtu", s.x, self.triangles, pd, cd,
                      {"time": np.array([s.t]), "travel": np.array([self.V * s.t])})
            self._checkpoint()
        except Exception as err:  # the cause (FAILED.txt, summary) must survive a broken state
            log.error("could not write the last good state: %s: %s", type(err).__name__, err)

    def _account_total(self):
        """Add the wall time since the last call to ``wall["total"]`` and the process CPU time to
        ``cpu_s`` (checkpoints carry both, so a resumed run's totals cover all its segments, even
        one whose process was killed: up to its last checkpoint)."""
        now, cpu = time.perf_counter(), time.process_time()
        self.c.wall["total"] = self.c.wall.get("total", 0.0) + now - getattr(self, "_wall_mark", now)
        self.c.cpu_s += cpu - getattr(self, "_cpu_mark", cpu)
        self._wall_mark, self._cpu_mark = now, cpu

    def _here(self) -> dict:
        """The run's resumable state now (not copied): what a checkpoint holds."""
        return {"state": self.state, "x0": self.x0, "triangles": self.triangles,
                "segments": self.segments, "counters": self.c,
                "filter_state": self.forces.filter_state, "cadence_min_quality": self.cadence.min_quality,
                "predictor": self._carried_predictor()}

    def _snapshot(self):
        """Remember the present as the last resume point (deep copies: later steps may reuse the
        arrays). Taken at the start and right after every remesh, the points where a regular
        checkpoint may be written; Ctrl-C writes it (:meth:`run`)."""
        self._resume_point = copy.deepcopy(self._here())

    def _checkpoint(self, point: dict | None = None):
        """Write ``checkpoint.npz`` of the present, or of a resume ``point`` (:meth:`_snapshot`),
        after flushing the force log, so a resume that truncates the log at the checkpoint time
        loses no row before it. The wall times are always those of the present."""
        self.forces.flush()
        self._account_total()
        p = self._here() if point is None else point
        counters = copy.copy(p["counters"])
        counters.wall, counters.cpu_s = dict(self.c.wall), self.c.cpu_s
        checkpoint.write_checkpoint(self.out / "checkpoint.npz", p["state"], p["x0"], p["triangles"],
                                    p["segments"], counters, self.scheme, filter_state=p["filter_state"],
                                    cadence_min_quality=p["cadence_min_quality"], predictor=p["predictor"],
                                    scene=self.scene.to_dict())
        if point is None and self.travel < self.travel_total * (1 - 1e-12):
            # a long run reports its progress: summary.json is rewritten at every checkpoint
            write_summary(self.out / "summary.json", metrics.summary(self, "running"))

    def _plots(self):
        tic = time.perf_counter()
        try:
            plot_forces(self.out / "forces.csv", self.out / "forces.png", window=self.scene.steady_window)
            plot_fields(self.state, self.triangles, self.out / "fields.png",
                        tool=self.tool0.position(self.state.t),
                        depth=self.scene.cut.depth_mm,
                        title=f"{self.scene.name}, {self.scheme}: travel {self.travel:.4g} mm")
        except Exception as err:  # plots are a convenience: never lose a finished run to them
            log.warning("plotting failed: %s", err)
        except KeyboardInterrupt:  # the run is complete and saved: Ctrl-C only skips the plots
            log.warning("plots skipped (interrupted); the run is complete")
        self.c.wall["output"] += time.perf_counter() - tic


def _one_blas_thread():
    """threadpoolctl's limit of every BLAS/OpenMP pool to one thread, or a no-op without it."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1)
