# The CFD validation profile: the grid-convergence study of the unsteady Re-100 cylinder (C_D and
# the Strouhal number on four meshes refined by sqrt 2) besides the steady Re-40 one of the
# default profile.  The Re-100 study is ~25 min of the default machine's 2 cores on three meshes
# (the finest, 16k cells, alone ~10 min) and ~1 h on four, which is why the default profile
# (CI, `dvc repro` on a laptop) runs only the steady one.
# Apply with:  leeway profile apply profiles/validation.yaml   (then dvc repro; only cfd_validate re-runs)
cfd_validate:
  grid_reynolds: [40.0, 100.0]
  grid_levels: 4
