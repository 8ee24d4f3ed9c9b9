"""The finite-volume solver: preservation, conservation, order, forces, a cylinder, failures."""

from dataclasses import replace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from leeway.cfd.finite_volume import FlowConditions, conservative, freestream, make_residual, mesh_arrays, primitive
from leeway.cfd.forces import strouhal_number, summarise, wall_force
from leeway.cfd.geometry import FAMILIES, Shape, outline, polygon_centroid, rasterise
from leeway.cfd.mesh import KIND, MeshSpec, generate_mesh, read_mesh
from leeway.cfd.solver import DivergenceError, SolverSettings, run


@pytest.fixture(scope="module", autouse=True)
def x64():
    """The solver runs in float64 here; scoped to this module (the library never switches it)."""
    with jax.enable_x64(True):
        yield


SMALL = MeshSpec(h_wall=0.08, h_near=0.2, h_wake=0.35, h_far=1.5, wake_length=6, upstream=10,
                 downstream=12, lateral=10)


@pytest.fixture(scope="module")
def cyl(tmp_path_factory):
    return read_mesh(generate_mesh(Shape("circle"), tmp_path_factory.mktemp("m") / "c.msh", SMALL))


def no_wall(m):
    """The same mesh with the body's edges made far-field: a uniform flow must stay uniform."""
    return replace(m, boundary_kind=np.where(m.boundary_kind == KIND["wall"], KIND["inlet"], m.boundary_kind))


def test_mesh_is_closed_and_tagged(cyl):
    s = np.zeros((cyl.n_cells, 2))
    fl = cyl.face_normal * cyl.face_length[:, None]
    np.add.at(s, cyl.face_left, fl)
    np.add.at(s, cyl.face_right[: cyl.n_interior], -fl[: cyl.n_interior])
    assert np.abs(s).max() < 1e-12  # every cell's outward normals sum to zero
    assert set(np.unique(cyl.boundary_kind)) == set(KIND.values())
    wall = cyl.face_length[cyl.n_interior:][cyl.boundary_kind == KIND["wall"]].sum()
    assert wall == pytest.approx(np.pi, rel=2e-3)


def test_freestream_preserved_on_irregular_mesh(cyl):
    m = no_wall(cyl)
    cond = FlowConditions(100.0, 0.2)
    res = jax.jit(make_residual(mesh_arrays(m), cond))
    u0 = freestream(m.n_cells, cond)
    r, _ = res(u0)
    assert float(jnp.abs(r).max()) < 1e-9 * cond.p_inf
    h = run(m, 100.0, SolverSettings(t_end=0.5, chunk=50, perturbation=0.0))
    np.testing.assert_allclose(h.state, np.asarray(u0), rtol=0, atol=1e-11 * cond.p_inf)


def test_conservation_mass_flux_balance(cyl):
    """Interior fluxes cancel: sum(A dU/dt) equals minus the net boundary flux, to round-off."""
    cond = FlowConditions(100.0, 0.2)
    ma = mesh_arrays(cyl, jnp.float64, np)
    rng = np.random.default_rng(1)
    w = np.asarray(primitive(freestream(cyl.n_cells, cond)))
    w = w * (1 + 0.02 * rng.standard_normal(w.shape))
    u = np.asarray(conservative(jnp.asarray(w)))
    residual = make_residual(ma, cond, xp=np)
    rhs, _ = residual(u)
    total = (rhs * cyl.area).sum(axis=1)
    flux = residual.face_flux(u)
    boundary = flux[:, cyl.n_interior:].sum(axis=1)
    scale = np.abs(flux).sum(axis=1)
    np.testing.assert_allclose(total, -boundary, rtol=0, atol=1e-12 * scale.max())
    # and the mass flux through the wall is zero: the body neither sucks nor blows
    wall = flux[0, cyl.n_interior:][cyl.boundary_kind == KIND["wall"]]
    assert np.abs(wall).max() < 1e-12 * scale[0]


def test_numpy_and_jax_residuals_agree(cyl):
    cond = FlowConditions(100.0, 0.2)
    rng = np.random.default_rng(2)
    u = np.asarray(freestream(cyl.n_cells, cond)) * (1 + 0.01 * rng.standard_normal((4, cyl.n_cells)))
    rj, fj = jax.jit(make_residual(mesh_arrays(cyl), cond))(jnp.asarray(u))
    rn, fn = make_residual(mesh_arrays(cyl, np.float64, np), cond, xp=np)(u)
    np.testing.assert_allclose(np.asarray(rj), rn, rtol=1e-9, atol=1e-9 * np.abs(rn).max())
    np.testing.assert_allclose(np.asarray(fj), fn, rtol=1e-9)


def _face_error(h, tmp_path):
    spec = MeshSpec(h_wall=h, h_near=h, h_wake=h, h_far=h, wake_length=1, upstream=10,
                    downstream=10, lateral=10)
    m = read_mesh(generate_mesh(Shape("square", 1.0), tmp_path / f"sq{h}.msh",
                                replace(spec, upstream=10, lateral=10)))
    f = lambda x, y: np.sin(0.7 * x) * np.cos(0.5 * y)
    ma = mesh_arrays(m, jnp.float64, np)
    q = f(*m.centroid.T)
    qext = np.r_[q, f(*m.ghost_pos.T)]
    dq = qext[ma.cell_nbr] - q                      # (3, N)
    gx, gy = (ma.lsq_x * dq).sum(0), (ma.lsq_y * dq).sum(0)
    side = q + ma.rx * gx + ma.ry * gy               # (3, N) values at the side midpoints
    exact = f(*m.face_mid[m.cell_faces.T].transpose(2, 0, 1))
    inner = np.hypot(*m.centroid.T) < 6
    return np.abs(side - exact)[:, inner].mean()


def test_reconstruction_is_second_order(tmp_path):
    e1, e2 = _face_error(0.8, tmp_path), _face_error(0.4, tmp_path)
    assert e1 / e2 > 3.0  # second order: the error falls ~4x when h halves


def test_force_integration_on_known_pressure_field():
    # p = a x on a circle of radius R: F = -a pi R^2 along x (divergence theorem)
    a, r = 3.0, 0.5
    n = 400
    th = (np.arange(n) + 0.5) * 2 * np.pi / n
    mid = r * np.c_[np.cos(th), np.sin(th)]
    length = np.full(n, 2 * r * np.sin(np.pi / n))
    into_body = -mid / r
    f = wall_force(a * mid[:, 0], np.zeros((n, 2, 2)), into_body, length)
    assert f[0] == pytest.approx(-a * np.pi * r * r, rel=1e-4) and abs(f[1]) < 1e-12
    # a uniform shear stress tau_xy = s on the same circle integrates to zero
    tau = np.zeros((n, 2, 2))
    tau[:, 0, 1] = tau[:, 1, 0] = 1.0
    assert np.abs(wall_force(np.zeros(n), tau, into_body, length)).max() < 1e-12


def test_quiescent_gas_feels_no_force(cyl):
    cond = FlowConditions(100.0, 0.2)
    w = np.tile(np.array([[1.0], [0.0], [0.0], [cond.p_inf]]), (1, cyl.n_cells))
    rhs, force = make_residual(mesh_arrays(cyl, jnp.float64, np), cond, xp=np)(
        np.asarray(conservative(jnp.asarray(w))))
    assert np.abs(force).max() < 1e-9 * cond.p_inf


def test_cylinder_re40_drag_in_sane_band(cyl):
    """A coarse steady Re-40 cylinder (~2k cells): C_D near the published 1.52-1.57."""
    h = run(cyl, 40.0, SolverSettings(steady=True, max_iters=6000, tol=1e-4, chunk=500))
    cd = h.cd[-50:].mean()
    assert 1.3 < cd < 1.9, cd
    assert abs(h.cl[-50:].mean()) < 0.1


def test_divergence_is_reported(cyl):
    with pytest.raises(DivergenceError, match=r"circle-test: .*diverged|negative density"):
        run(cyl, 100.0, SolverSettings(t_end=20.0, cfl=40.0, chunk=20), label="circle-test")


def test_strouhal_and_summary_on_synthetic_signal():
    t = np.linspace(0, 60, 6001)
    cl = 0.33 * np.sin(2 * np.pi * 0.165 * t) + 0.01
    assert strouhal_number(t, cl) == pytest.approx(0.165, rel=3e-3)
    s = summarise(t, 1.33 + 0.01 * np.sin(4 * np.pi * 0.165 * t), cl, 20.0)
    assert s.cd_mean == pytest.approx(1.33, abs=1e-3) and s.cl_amplitude == pytest.approx(0.33, abs=1e-3)
    assert strouhal_number(t, np.full_like(t, 0.2)) == 0.0
    with pytest.raises(ValueError, match="averaging window"):
        summarise(t, cl, cl, 100.0)


@pytest.mark.parametrize("family", FAMILIES)
def test_every_family_meshes_and_rasterises(family, tmp_path):
    shape = Shape(family, 1.0, 30.0, 0.5 if family != "square" else 1.0)
    m = read_mesh(generate_mesh(shape, tmp_path / "g.msh", SMALL))
    assert m.n_cells > 500
    img = rasterise(outline(shape), 128, 2.5)
    assert img.shape == (128, 128) and img.dtype == np.uint8
    ys, xs = np.nonzero(img > 127)
    assert abs(xs.mean() - 63.5) < 3 and abs(ys.mean() - 63.5) < 3  # centred on the area centroid
    frac = np.isin(img, (0, 255)).mean()
    assert frac > 0.95  # binary-like: only the edge pixels are grey
    assert np.allclose(polygon_centroid(outline(shape)), 0.0, atol=1e-9)
