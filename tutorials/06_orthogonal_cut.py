# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # An orthogonal cut from a scene file
#
# The earlier tutorials took the pieces apart: the material point, locking, the two integrators,
# the tool contact, the remeshing. This one puts them together the way a user does: a **scene**
# (a commented TOML file that declares everything a run models) goes into the driver
# (`pfem_skfem.cutting.run.CuttingRun`), which writes forces, VTK frames, a checkpoint and a summary
# into a folder. The case is the paper's reference cut (docs/physics.md §8: AISI 4340, depth of cut
# 0.1 mm, rake 0°, tip radius 0.025 mm) at 10 m/s, on the coarse mesh of the shipped demo scene.
# It illustrates how to:
#
# * load the demo scene, read what each section declares, change keys from Python and have the
#   change validated (a bad value raises a `SceneError` that names the key);
# * run a short cut with the implicit and the explicit scheme, and handle a run that fails
#   (`RunFailure`: where the last good state is, and what to do with it);
# * read `forces.csv`, plot the cutting and feed force against tool travel and put the steady
#   values beside the paper's Table 6;
# * look at the chip: the final mesh with the tool, the von Mises stress, temperature, plastic
#   strain rate and pressure fields, and the VTK series for ParaView (read back with meshio);
# * know which scene keys trade speed for accuracy, and measure one of them.
#
# Environment: `PFEM_TUTORIAL_OUT` (output folder, default `./tutorial06_out`),
# `PFEM_TUTORIAL_QUICK=1` (implicit only, 0.01 mm of travel: a few seconds). Without it the cut is
# 0.1 mm long with both schemes plus a small time-step study: a few minutes on 2 cores. The plots
# are drawn when it runs as a script (or in a notebook), each in the section it belongs to and left
# open (a notebook shows it under its cell); the numbers it teaches are collected in
# `key_numbers`, which `tests/test_tutorials.py` checks.

# %%
import json
import os
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import matplotlib

if "ipykernel" not in sys.modules:       # a script run: draw into files, never open windows
    matplotlib.use("Agg")
import matplotlib.pyplot as plt
import meshio
import numpy as np

from pfem_skfem import io as output
from pfem_skfem.cutting import SCHEMA, Scene, SceneError, demo_scene_path, load_scene
from pfem_skfem.cutting import CuttingRun, RunFailure

OUT = Path(os.environ.get("PFEM_TUTORIAL_OUT", "tutorial06_out"))
QUICK = os.environ.get("PFEM_TUTORIAL_QUICK", "0") == "1"
INTERACTIVE = "ipykernel" in sys.modules
OUT.mkdir(parents=True, exist_ok=True)

TRAVEL = 0.01 if QUICK else 0.1                      # mm of tool travel
SCHEMES = ("implicit",) if QUICK else ("implicit", "explicit")

# %% [markdown]
# ## 1. The scene: what a run models
#
# `load_scene` reads a TOML file and validates every key against
# `pfem_skfem.cutting.scene.loader.SCHEMA` (type, unit in the key's name, allowed range, default).
# The shipped demo scene (`demo_scene_path()`) comments every key; here is what each section
# declares and the values the demo gives them. Keys the file leaves out take the schema defaults.

# %%
scene = load_scene(demo_scene_path())
print(f"scene {scene.name!r} from {demo_scene_path()}")
SECTIONS = {
    "scene": "name and description (the name is used for output folders)",
    "workpiece": "the block that is cut: size and initial temperature",
    "material": "Johnson-Cook preset and optional overrides of any parameter",
    "tool": "rigid tool geometry, friction and the implicit penalty scale",
    "cut": "depth of cut, cutting speed, tool travel, initial gap",
    "scheme": "time integrator (explicit/implicit) and element (mixed/irreducible)",
    "physics": "what is modelled: heat equation, strain-rate term",
    "mesh": "initial particle spacing, critical distance h_min, refinement",
    "remesh": "remeshing cadence (tool travel) and the quality trigger",
    "explicit": "stable time step: CFL factor and rule",
    "implicit": "steps per mm, Newton tolerance, iterations and step cuts",
    "output": "frame, force and checkpoint cadences, force filter, steady window, plots",
}
for section, keys in scene.to_dict().items():
    print(f"\n[{section}]  -- {SECTIONS[section]}")
    for key, value in keys.items():
        if value is not None:            # None: not set, the preset's value is used
            print(f"  {key:24s} = {value!r:12}  # {SCHEMA[section][key].doc}")

# %% [markdown]
# A `Scene` is typed and immutable: one frozen dataclass per section, read by attribute in the
# file's units (`scene.cut.travel_mm` in mm, `scene.cut.speed_m_s` in m/s; the conversion to the
# core's units happens in `scene.derived`, `Scene.speed`, `Scene.material()`). `[tool]` and
# `[material]` are `scene.tool_section` and `scene.material_section`: `scene.tool()` and
# `scene.material()` are the tool and the Johnson-Cook parameters they describe.
#
# An edit is `scene.replace(section={key: value})`: it returns a new scene, validated as a whole
# exactly as a file is on load (values, cross-key rules, what the scene means), so a bad edit
# raises a `SceneError` before anything runs. The `scene.toml` a run writes beside its results is
# `Scene.to_toml()`, so a `resume_run` of that folder continues with what ran.


# %%
scene = scene.replace(
    cut={"travel_mm": TRAVEL},
    # the demo's window [0.05, 0.1] fits its own 0.1 mm of travel only
    output={"steady_window_mm": [0.6 * TRAVEL, TRAVEL],
            "frame_every_mm": TRAVEL / 4,       # 5 VTK frames
            "plots": False},                    # we draw the plots ourselves below
)
print(f"travel {scene.cut.travel_mm} mm, steady window {scene.steady_window} mm, "
      f"V = {scene.speed:g} mm/s")

# %% [markdown]
# A bad value raises a `SceneError` before any work starts, and the message names the key and what
# is allowed: a value out of range, a typo in a key name, a cross-key rule.

# %%
for changes in ({"cut": {"travel_mm": -0.1}},
                {"mesh": {"spacing_fine": 0.02}},
                {"mesh": {"h_min_mm": 0.05}},
                {"scheme": {"name": "rk4"}}):
    try:
        scene.replace(**changes)
    except SceneError as err:
        print(f"{json.dumps(changes):38s} -> SceneError: {err}")
    else:
        raise AssertionError(f"{changes} should have been rejected")

# %% [markdown]
# ## 2. A short cut with each scheme
#
# `CuttingRun(scene, out_dir)` builds the workpiece (a graded particle cloud: fine in the layer
# that is cut), the tool (rake face `cut.start_gap_mm` to the right of the workpiece, moving in −x
# at V) and the integrator; `run()` steps to the scene's travel and returns the summary dict (also
# written as `summary.json`). `run_scene(scene, out_dir, scheme=...)` is the one-line version; we
# keep the `CuttingRun` object to get at the final state, mesh and tool.
#
# A run that goes numerically wrong (Newton does not converge after all its step cuts, a remesh
# fails, a particle is lost through the tool) raises `RunFailure` **after** writing the last good
# state: `failure.vtu` (open it in ParaView beside the frames), `checkpoint.npz`, `FAILED.txt`
# with the cause, and `summary.json` with `status = "failed: …"`. The usual cures are in Sect. 5
# (more implicit steps, a smaller CFL factor, a finer `h_min`), and the run is started again.

# %%
def run_cut(scene: Scene, out_dir: Path, *, must_succeed: bool):
    """Run a scene; on RunFailure print where the last good state is and return (run, None)."""
    run = CuttingRun(scene, out_dir, progress=INTERACTIVE, overwrite=True)
    tic = time.perf_counter()
    try:
        summary = run.run()
    except RunFailure as err:
        if must_succeed:
            raise
        print(f"  {scene.scheme.name} run FAILED after {time.perf_counter() - tic:.1f} s: {err}")
        print(f"  last good state: {out_dir / 'failure.vtu'} and {out_dir / 'checkpoint.npz'} "
              f"(cause in {out_dir / 'FAILED.txt'})")
        return run, None
    summary["wall_s"] = time.perf_counter() - tic
    return run, summary


runs = {}
for scheme in SCHEMES:
    sc = scene.replace(scheme={"name": scheme})
    run, summary = run_cut(sc, OUT / scheme, must_succeed=QUICK)
    if summary is None:
        continue
    runs[scheme] = (run, summary)
    print(f"{scheme:8s}: {summary['travel_mm']:.3f} mm in {summary['wall_s']:.1f} s, "
          f"{summary['steps']} steps of {summary['time_step_s']:.2e} s, "
          f"{summary['remeshes']} remeshes, particles {summary['particles_start']} -> "
          f"{summary['particles_end']}")
if not runs:
    raise SystemExit("no run succeeded: nothing to plot")

# %% [markdown]
# ### A failure on purpose
#
# To see the failure path without waiting for one: allow Newton a single iteration and no step
# cuts. The first step that touches the tool cannot converge, and the run stops at once.

# %%
bad = scene.replace(scheme={"name": "implicit"},
                    implicit={"max_iterations": 1, "max_cuts": 0})
fail_dir = OUT / "failure_demo"
_, fail_summary = run_cut(bad, fail_dir, must_succeed=False)
if fail_summary is None:
    status = json.loads((fail_dir / "summary.json").read_text())["status"]
    print(f"  summary.json status: {status[:60]}...")
    print(f"  files left: {sorted(p.name for p in fail_dir.iterdir())}")
else:
    print("  (the run converged with one Newton iteration per step this time)")

# %% [markdown]
# ## 3. Forces
#
# `forces.csv` holds, every `output.force_every_mm` of travel (or every step, if a step is longer),
# the mean contact force of the tool over the interval, F_c along the cut and F_f normal to it, N/mm
# (per mm of thickness: plane strain, docs/physics.md §2), raw and causally low-pass filtered
# (`output.filter_wavelength_mm`, the paper's Fig. 15). `output.read_forces` returns its columns.
#
# The package's own plot functions (`output.plot_forces`, `plot_mesh`, `plot_fields`) write a PNG
# file and close their figure, so that a long run keeps none in memory; `show_png` puts such a file
# on a figure of its own, shown here like the others.

# %%
def show_png(path):
    """A figure showing the PNG file ``path`` pixel for pixel (left open, like the others)."""
    img = plt.imread(path)
    dpi = 100
    fig = plt.figure(figsize=(img.shape[1] / dpi, img.shape[0] / dpi), dpi=dpi)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.imshow(img)
    ax.set_axis_off()
    return fig


def plot_force_histories(out):
    """Raw and filtered F_c and F_f of every run, and the package's own plot of the first."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharex=True, constrained_layout=True)
    for scheme, (run, summary) in runs.items():
        d = output.read_forces(out / scheme / "forces.csv")
        for ax, key in zip(axes, ("Fc", "Ff")):
            line, = ax.plot(d["travel_mm"], d[f"{key}_N_per_mm"], lw=0.6, alpha=0.4)
            ax.plot(d["travel_mm"], d[f"{key}_filtered_N_per_mm"], color=line.get_color(), lw=2,
                    label=f"{scheme} (filtered)")
    for ax, name in zip(axes, ("cutting force F_c", "feed force F_f")):
        ax.axvspan(*scene.steady_window, color="0.9", zorder=0, label="steady window")
        ax.set(xlabel="tool travel (mm)", ylabel="N/mm", title=name)
        ax.legend(fontsize=8)
    fig.savefig(out / "06_forces.png", dpi=110)

    # the package's own plot, with the paper's values as dashed lines
    output.plot_forces(out / first / "forces.csv", out / f"06_forces_{first}.png",
                       window=scene.steady_window, paper={"Fc": 180.2, "Ff": 61.3},
                       paper_label="paper 10 m/s", title=f"{first}, demo mesh")
    show_png(out / f"06_forces_{first}.png")


first = next(iter(runs))
if __name__ == "__main__":
    plot_force_histories(OUT)

# %% [markdown]
# The summary's steady force is the mean of the raw samples over the steady window. The paper's
# Table 6 gives, at 10 m/s after 1 mm of travel on a mesh with h_min = 0.004 mm:
# F_c = 180.2 N/mm (implicit) / 179.7 N/mm (explicit), F_f = 61.3 / 59.6 N/mm (forces per mm of
# thickness: the summary's keys and the CSV's columns end in `_N_per_mm`, see `summary["units"]`).

# %%
PAPER = {"implicit": (180.2, 61.3), "explicit": (179.7, 59.6)}


def steady(summary: dict) -> tuple[float, float]:
    """(F_c, F_f) steady forces of a summary, N/mm (NaN where the window held no sample)."""
    st = summary["steady"]
    return tuple(np.nan if st.get(k) is None else st[k] for k in ("Fc_N_per_mm", "Ff_N_per_mm"))


print(f"{'scheme':9s} {'F_c N/mm':>8s} {'paper':>7s} {'F_f N/mm':>8s} {'paper':>7s} "
      f"{'wall (s)':>9s}")
for scheme, (run, summary) in runs.items():
    fc, ff = steady(summary)
    print(f"{scheme:9s} {fc:8.1f} {PAPER[scheme][0]:7.1f} {ff:8.1f} {PAPER[scheme][1]:7.1f} "
          f"{summary['wall_s']:9.1f}")
print(f"Caveat: {TRAVEL} mm of travel on the demo mesh (spacing {scene.mesh.spacing_fine_mm} mm, "
      f"h_min {scene.mesh.h_min_mm} mm) is far from the paper's steady state (1 mm of travel, "
      "h_min 0.004 mm, ~5700 particles): the chip is still forming, the feed force is still "
      "building up (it comes from the tip and flank riding on the new surface), a coarse mesh is "
      "stiff (forces come out high), and the filtered curve lags by about one filter wavelength "
      f"({scene.output.filter_wavelength_mm} mm). Expect the right order of magnitude, not the "
      "paper's numbers.")

# %% [markdown]
# ## 4. The chip
#
# The final particle cloud and mesh, with the tool at its final position
# (`run.tool0` is the tool at t = 0, `run.tool0.position(t)` the tool at time t), zoomed on the
# tip. Then the fields of the paper's Figs. 5–17: von Mises stress, temperature, plastic strain
# rate and pressure (`output.plot_fields`: matplotlib, zoomed on the cutting zone by default, with
# axes in mm; pressure on a blue–red map centred at zero, blue in compression).

# %%
run, summary = runs[first]
zoom = 0.15 if QUICK else 0.25


def plot_chip(out):
    """The final mesh with the tool (zoomed and whole) and four fields of the paper's figures."""
    run, summary = runs[first]
    tool = run.tool0.position(run.state.t)
    output.plot_mesh(run.state.x, run.triangles, out / "06_mesh.png", tool=tool, zoom=zoom,
                     title=f"{first}: {run.state.x.shape[0]} particles after "
                           f"{summary['travel_mm']:.3f} mm")
    output.plot_mesh(run.state.x, run.triangles, out / "06_mesh_whole.png", tool=tool)
    backend = output.plot_fields(run.state, run.triangles, out / "06_fields.png",
                                 fields=("von_mises", "temperature", "eps_p_rate", "pressure"),
                                 tool=tool, zoom=zoom,
                                 title=f"{first}, travel {summary['travel_mm']:.3f} mm")
    print(f"fields drawn with {backend}")
    for name in ("06_mesh.png", "06_mesh_whole.png", "06_fields.png"):
        show_png(out / name)


chip = summary["chip"]
print(f"chip: {chip['particles_lifted']} particles lifted above the surface, highest point "
      f"{chip['max_height_mm']:.3f} mm (surface at {scene.workpiece.height_mm} mm), thickness "
      + ("not yet measurable" if chip["thickness_mm"] is None
         else f"{chip['thickness_mm']:.3f} mm"))
print(f"{'maximum':22s} {'this run':>10s} {'paper (10 m/s, 1 mm)':>21s}")
for label, key, paper in (("von Mises (MPa)", "max_von_mises_MPa", 1344.0),
                          ("temperature (K)", "max_temperature_K", 920.0),
                          ("plastic strain rate (1/s)", "max_strain_rate_1_s", 7e5)):
    print(f"{label:26s} {summary[key]:10.4g} {paper:17.4g}")
if __name__ == "__main__":
    plot_chip(OUT)

# %% [markdown]
# Every `output.frame_every_mm` the driver wrote a frame of the VTK series
# `<out>/<scheme>/frames/frame.pvd`: open that file in ParaView to scrub through the cut (the
# `.pvd` lists only complete frames, with the time in seconds), with `frames/tool.pvd` beside it
# for the tool. Every array carries its unit in its name (`temperature [K]`, `von_mises [MPa]`),
# which is where ParaView shows it; `pressure` is positive in tension, and `PRESS` beside it is the
# same with the sign of Abaqus' `PRESS` (positive in compression). Each `frame_*.vtu` is readable
# with meshio (or `pyvista.read`); `output.read_frame` gives the fields under their plain names.
# Here is what the last one holds.

# %%
pvd = OUT / first / "frames" / "frame.pvd"
datasets = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
last = pvd.parent / datasets[-1].get("file")
print(f"{pvd}: {len(datasets)} frames; last {last.name} "
      f"at t = {float(datasets[-1].get('timestep')):.3e} s")
mesh = meshio.read(last)
print(f"  {len(mesh.points)} points, {sum(len(c.data) for c in mesh.cells)} triangles")
print("  point arrays: " + ", ".join(mesh.point_data))
print("  cell arrays:  " + ", ".join(mesh.cell_data))
print("  field data: "
      + ", ".join(f"{k} = {np.ravel(v)[0]:.4g}" for k, v in mesh.field_data.items()))
points, triangles, point_data, cell_data, _ = output.read_frame(last)
print(f"  check: max von Mises in the file {cell_data['von_mises'].max():.1f} MPa, "
      f"PRESS = -pressure: {np.array_equal(point_data['PRESS'], -point_data['pressure'])}")

# %% [markdown]
# ### Watch the chip form
#
# `pfem-skfem animate RUN --field temperature --out chip.gif` draws every frame of a run in one
# fixed window, with the tool, the colour bar fixed over the whole run and the time and travel on
# each frame (the paper's Figs. 7–12 are frames of such a film). From Python,
# `chip_animation(run_dir, field)` returns the matplotlib animation itself (a notebook shows it
# under its cell) and `animate_run` writes the file.

# %%
from pfem_skfem.cutting.saved import animate_run, chip_animation  # noqa: E402

if __name__ == "__main__":
    anim, film = chip_animation(OUT / first, "temperature", fps=3)
    written = animate_run(OUT / first, "temperature", OUT / "06_chip.gif", fps=3)
    print(f"{film['frames']} frames, temperature {film['clim'][0]:.0f}-{film['clim'][1]:.0f} K "
          f"over the run; written {written['out']}")
    film_html = anim.to_jshtml()                 # the player: every frame as an image
    if INTERACTIVE:
        from IPython.display import HTML, display
        display(HTML(film_html))

# %% [markdown]
# ## 5. Which knobs trade speed for accuracy
#
# Every knob that trades one for the other is a scene key (docs/physics.md §1). What each costs
# and buys (the paper's values in brackets):
#
# | key | cost when made finer | what it buys |
# |---|---|---|
# | `mesh.spacing_fine_mm` (demo 0.04) | particles ∝ 1/s²; explicit step ∝ s, so explicit cost ∝ 1/s³ | resolution of the shear zone and chip; forces converge with it |
# | `mesh.h_min_mm` (demo 0.01, paper 0.004) | more particles near the tip; the explicit stable step ∝ h_min | a resolved tip radius (0.025 mm) and contact; fewer particles lost through the tool |
# | `implicit.steps_per_mm` (demo and paper 2500) | implicit cost ∝ steps (fewer Newton iterations each) | time accuracy; fewer Newton failures and step cuts, smaller penalty penetration |
# | `explicit.cfl` (0.8) / `explicit.time_step_rule` (`min`) | explicit cost ∝ 1/C; `min` is the most cautious rule | stability margin; `paper` (Eq. 69) or `element` take larger steps on good meshes |
# | `explicit.mass_scaling` (1, paper: none) | explicit cost ∝ 1/√f: *larger* is cheaper | nothing: it buys speed at the price of f times the chip's inertia; safe while the guard's chip kinetic / internal energy stays below 0.01 (f ≲ 1600 at 1 m/s, ≲ 100 at 5 m/s: `validation/results/mass_scaling.md`) |
# | `remesh.every_mm` (0.002) | one Delaunay + transfer per remesh | element quality; less diffusion of the transferred fields if *less* frequent |
# | `scheme.formulation` (`mixed`) | `mixed` adds the pressure field and the PPP stabilization | no volumetric locking: `irreducible` is cheaper but over-predicts F_c by ~6 % and its pressure oscillates (Sect. 7.5) |
# | `physics.thermal` (true) | one staggered heat solve per step | thermal softening: lower forces, the temperature field; `false` is isothermal |
#
# The scheme itself is the biggest knob: the explicit step is bounded by the smallest element
# (~0.6 ns here), the implicit one only by accuracy and Newton convergence, so the implicit scheme
# wins at low cutting speed and the explicit one at high speed (the paper's crossover ~27 m/s).
#
# A tiny measurement of one knob: the implicit step count over a short travel. The wall time falls
# less than in proportion to the steps (remeshing every 0.002 mm costs the same at any step count,
# and a longer step needs a few more Newton iterations). Compare how far the force moves between
# step counts with its distance from the paper's value: on the demo mesh the mesh, not the time
# step, limits the accuracy, and over so short a window the feed force is mostly the chatter of the
# few particles at the tip.

# %%
study_travel = 0.006 if QUICK else 0.04
study_steps = (500, 1000) if QUICK else (500, 1000, 2000)
print(f"implicit, {study_travel} mm of travel:")
print(f"{'steps/mm':>9s} {'steps':>6s} {'Newton/step':>11s} {'wall (s)':>9s} {'F_c N/mm':>8s} "
      f"{'F_f N/mm':>8s}")
study = {}
for n in study_steps:
    sc = scene.replace(scheme={"name": "implicit"}, implicit={"steps_per_mm": float(n)},
                       cut={"travel_mm": study_travel},
                       output={"steady_window_mm": [0.5 * study_travel, study_travel],
                               "frame_every_mm": study_travel})
    _, s = run_cut(sc, OUT / f"steps_{n}", must_succeed=QUICK)
    if s is None:
        continue
    fc, ff = steady(s)
    study[n] = (fc, ff)
    print(f"{n:9d} {s['steps']:6d} {s['newton_iterations_per_step']:11.2f} {s['wall_s']:9.2f} "
          f"{fc:8.1f} {ff:8.1f}")
if len(runs) == 2:
    si, se = runs["implicit"][1], runs["explicit"][1]
    print(f"main runs, {TRAVEL} mm: implicit {si['wall_s']:.1f} s ({si['steps']} steps), explicit "
          f"{se['wall_s']:.1f} s ({se['steps']} steps of {se['time_step_s']:.2e} s)")

# %%
# the numbers this tutorial is about (tests/test_tutorials.py checks them)
key_numbers = {
    "travel_mm": TRAVEL,
    "paper": PAPER,                                    # N, Table 6 (10 m/s, 1 mm of travel)
    "steady": {sch: steady(sm) for sch, (_, sm) in runs.items()},   # (F_c, F_f), N
    "steps": {sch: sm["steps"] for sch, (_, sm) in runs.items()},
    "remeshes": {sch: sm["remeshes"] for sch, (_, sm) in runs.items()},
    "remesh_every_mm": scene.remesh.every_mm,
    "max_rel_area_change": {sch: sm["max_rel_area_change"] for sch, (_, sm) in runs.items()},
    "max_penetration_mm": {sch: sm["max_penetration_mm"] for sch, (_, sm) in runs.items()},
    "max_von_mises_MPa": {sch: sm["max_von_mises_MPa"] for sch, (_, sm) in runs.items()},
    "particles": {sch: (sm["particles_start"], sm["particles_end"])
                  for sch, (_, sm) in runs.items()},
    "failure_demo_failed": fail_summary is None,
    "study_steady": study,                             # steps/mm -> (F_c, F_f), N
}

# %% [markdown]
# ## Exercises
#
# 1. **Longer cut.** The demo scene stops at 0.1 mm (`pfem-skfem run` on the demo file runs it
#    whole). Run twice as far (`scene.replace(cut={"travel_mm": 0.2}, output={"steady_window_mm":
#    [0.1, 0.2]})`). When does the feed force appear, and when does
#    `summary["chip"]["thickness_mm"]` become measurable? Compare the chip thickness with the depth
#    of cut (the chip compression ratio).
# 2. **Mesh convergence.** Repeat the short implicit cut with `mesh.spacing_fine_mm` = 0.04, 0.03,
#    0.02 (keep `h_min_mm` below the spacing). Plot F_c and wall time against the particle count.
#    Which cost exponent do you measure, and how does it compare with the 1/s² of the table?
# 3. **Locking.** Switch `scheme.formulation` to `"irreducible"` and compare F_c and the pressure
#    panel of `06_fields.png` with the mixed run (paper Sect. 7.5, Figs. 20–21).
# 4. **Heat.** Turn `physics.thermal` off. How much does the cutting force rise without thermal
#    softening, and how much wall time does the heat solve cost per step?
# 5. **Speed.** Run 1 m/s and 30 m/s with both schemes (`cut.speed_m_s`; fix
#    `implicit.steps_per_mm`). Which scheme is cheaper at each speed? The explicit step count per
#    mm grows with V, the implicit one does not: estimate where they cross and compare with the
#    paper's ~27 m/s.
# 6. **Failure and resume.** Make a run fail with a contact penalty far too soft to hold the
#    workpiece back: `scene.replace(tool={"penalty_scale": 0.001, "penalty_floor_E_hmin": 0.0})`
#    stops within about 20 implicit steps with `RunFailure: particle … lost through the tool: it is
#    6.00e-03 mm inside (limit 5.00e-03 mm = h_min/2)` (fewer steps per mm, by contrast, do not make
#    the demo fail: the implicit scheme is unconditionally stable and cuts a step that does not
#    converge). Open `failure.vtu` and the last frames in ParaView to see where it went wrong, then
#    interrupt a good run with Ctrl-C and continue it with
#    `pfem_skfem.cutting.run.resume_run(out_dir)`. Why must the scene written as `scene.toml` be
#    the one that ran (Sect. 1)?
