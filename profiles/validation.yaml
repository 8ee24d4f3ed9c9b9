# The CFD validation profile: the grid-convergence study of the unsteady Re-100 cylinder (C_D and
# the Strouhal number on four meshes refined by sqrt 2) besides the steady Re-40 one of the
# default profile.  Its four cases beyond the default profile's took 22 min of the default
# machine's 2 cores (2026-12-14; reports/validation_profile/), which is why the default profile
# (CI, `dvc repro` on a laptop) runs only the steady one.
# Apply with:  leeway profile apply profiles/validation.yaml   (then dvc repro; only cfd_validate re-runs)
cfd_validate:
  grid_reynolds: [40.0, 100.0]
  grid_levels: 4
