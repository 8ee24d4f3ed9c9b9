"""CFD labelling (paper §II-B.1): geometries, gmsh meshes, a JAX finite-volume
compressible Navier-Stokes solver, wall forces, and the Cd/Cl sweep."""
