"""Write the paper's reference scenes (docs/physics.md §8) into validation/scenes/.

One file per cutting speed of Tables 4–6 (1 mm of travel up to 20 m/s, 0.5 mm above, Table 5),
for the scheme given in the file (the CLI's ``--scheme`` runs the other). Every key is commented.
Run: ``python validation/make_scenes.py``.
"""

from pathlib import Path

TEMPLATE = '''# AISI 4340 orthogonal cut at {speed:g} m/s: the reference case of the paper (docs/physics.md §8).
# Units are part of every key's name. Keys left out take the defaults of pfem_skfem/scene.py.

[scene]
name = "aisi4340_{speed:g}"              # short name, used for output folders
description = "Paper Sect. 7, {speed:g} m/s"   # free text: 2 x 0.5 mm workpiece, d = 0.1 mm, rake 0, flank 5 deg, R = 0.025 mm

[workpiece]
length_mm = 2.0                   # workpiece length along x (mm), > 0
height_mm = 0.5                   # workpiece height along y (mm), > 0
temperature_K = 293.0             # initial temperature (K); bottom and left edges stay at it

[material]
preset = "AISI_4340"              # Johnson-Cook parameters of the paper's Tables 1-2
# any parameter can be overridden, e.g. A_MPa = 792.0, C = 0.014, conductivity_W_mK = 50.0

[tool]
rake_angle_deg = 0.0              # rake angle from the vertical (deg), in (-45, 45)
flank_angle_deg = 5.0             # flank angle from the horizontal (deg), in (0, 30)
radius_mm = 0.025                 # tip radius (mm), >= 0 (0 = sharp tool)
friction = 0.0                    # Coulomb coefficient, in [0, 1]; the paper's cases are frictionless
penalty_scale = 1000.0            # contact = "penalty": kappa = scale * m_node / h^2, > 0 (Eq. 86: 1, too soft)
penalty_floor_E_hmin = 100.0      # contact = "penalty": lower bound of kappa, in units of E * h_min (N/mm), >= 0
contact = "augmented"             # implicit contact: "augmented" (Uzawa per step, force independent of kappa) or "penalty"
penalty_E_hmin = 100.0            # augmented: penalty kappa = this * E * h_min (N/mm), > 0; sets only the Uzawa rate
penetration_tol_mm = 0.0          # augmented: largest |gap| of a node carrying force (mm), >= 0; 0 = 0.005 * h_min
max_augmentations = 30            # augmented: Uzawa updates per step before the step is cut
implicit_impact = "inelastic"     # implicit: "inelastic" zeroes the normal velocity of a node the tool stops (as explicit), "elastic" keeps the trapezoidal reflection
penalty_smoothing = 0.0           # one-sided C1 blend of the contact kink over this fraction of h_min (0 = none), in [0, 1]

[cut]
depth_mm = 0.1                    # depth of cut (mm), < workpiece height
speed_m_s = {speed:g}                 # cutting speed (m/s), in (0, 300] (the range tested with both schemes)
travel_mm = {travel:g}                 # tool travel simulated (mm) (paper: 1 mm, 0.5 mm above 20 m/s)
start_gap_mm = 0.002              # true distance between tool and workpiece at t = 0 (mm), >= 0

[scheme]
name = "{scheme}"               # "explicit" (central difference) or "implicit" (trapezoidal Newton)
formulation = "mixed"             # "mixed" (P1/P1 + PPP, locking-free) or "irreducible" (locks)
assembly = "kernels"              # "kernels" (compiled, proven equal to the forms) or "forms" (every operator
                                  # through the scikit-fem forms: slow, for teaching and for checking the kernels)

[physics]
thermal = true                    # solve the heat equation (staggered, isothermal split)
rate_dependent = true             # Johnson-Cook strain-rate term

[mesh]
spacing_fine_mm = 0.025           # initial particle spacing in the layer that is cut (mm)
spacing_coarse_mm = 0.1           # initial spacing at the bottom (mm), >= spacing_fine_mm
fine_depth_mm = 0.15              # thickness of the fine top layer (mm), >= depth of cut
h_min_mm = 0.004                  # critical distance: no two particles closer (mm) (paper: 0.004)
refine_tolerance_MPa_s = 1e7      # elements with plastic power sigma*eps_rate above this get a particle
keep_boundary = true              # never remove boundary particles (area kept to round-off)

[remesh]
every_mm = 0.002                  # tool travel between remeshes (mm) (paper: 0.002)
min_quality = 0.1                 # remesh earlier if an element's shape ratio drops below this
# thresholds of the remeshing pipeline, in units of [mesh] h_min_mm (the defaults shown)
insert_distance_hmin = 1.0        # an element gets a particle only if its centroid is this far from its vertices, > 0
segment_distance_hmin = 0.5       # interior particles closer than this to a boundary segment are removed, in [0, 1]
sliver_altitude_hmin = 0.1        # an element lower than this loses its interior vertex opposite the longest edge, in [0, 1]
tool_insertion_clearance_hmin = 1.0   # no particle inserted where the element centroid is closer than this to the tool, >= 0
boundary_angle_tol_deg = 1.0      # (keep_boundary = false) a boundary particle is removable where its segments turn by less (deg), in [0, 90]
conform_dip_hmin = 0.02           # a boundary segment dipping deeper than this into the tool gets a particle on its surface, in (0, 1]
conform_max_piece_hmin = 2.0      # boundary segments shorter than this are not split at the tool, >= 2

[explicit]
cfl = 0.8                         # C of Eq. 69, in (0, 1]
time_step_rule = "min"            # "min" of paper (Eq. 69) and global estimates, "paper", "global" or "element"
mass_scaling = 1.0                # factor f on the inertial (lumped) mass, in [1, 1e4]; the step grows by sqrt(f), rho*c stays; explicit only (paper: none)
mass_scaling_kinetic_limit = 0.01 # with mass_scaling > 1: stop when the chip's kinetic energy exceeds this fraction of the internal energy, in (0, 1]

[implicit]
steps_per_mm = 2500               # time steps per mm of tool travel (paper Table 3: 2500)
tolerance = 1e-4                  # residual tolerance of Eqs. 63-64 (and heat, 67-68), in (0, 0.01]
correction_tolerance = 1e-3       # correction test |du| <= TOL |u| of Eqs. 63-64, in (0, 0.01]; 1e-4..1e-2 give the same forces (validation/results/newton_tolerance.md)
reuse_factorization = true        # modified Newton where Newton converges fast (same tests, fewer factorizations); false = full Newton
max_iterations = 15               # Newton iterations before the step is cut in half
max_cuts = 6                      # step halvings before the run stops with an error

[output]
frame_every_mm = 0.05             # VTK frame cadence (mm of travel)
force_every_mm = 0.0004           # force sample cadence (mm of travel); each sample is the interval mean
checkpoint_every_mm = 0.02        # checkpoint cadence (mm of travel)
filter_wavelength_mm = 0.02       # low-pass cut-off wavelength of the filtered force (mm of travel)
steady_window_mm = [{wa:g}, {wb:g}]       # travel window of the steady cutting and feed forces (mm)
plots = true                      # write forces.png and fields.png at the end
'''

HERE = Path(__file__).parent / "scenes"


def main():
    HERE.mkdir(exist_ok=True)
    for speed in (1, 3, 5, 7, 10, 13, 15, 17, 20, 23, 25, 26, 27, 28, 29, 30):
        travel = 1.0 if speed <= 20 else 0.5
        text = TEMPLATE.format(speed=speed, travel=travel, scheme="explicit" if speed >= 27 else "implicit",
                               wa=0.5 * travel, wb=travel)
        (HERE / f"aisi4340_{speed}.toml").write_text(text)


if __name__ == "__main__":
    main()
