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

pytestmark = pytest.mark.xla_optimized      # flow integrations: the optimised programs repay their compile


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
    for scheme in ("explicit", "implicit"):
        h = run(m, 100.0, SolverSettings(t_end=0.5, chunk=50, perturbation=0.0, scheme=scheme, mach=0.2))
        np.testing.assert_allclose(h.state, np.asarray(u0), rtol=0, atol=1e-11 * cond.p_inf, err_msg=scheme)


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


def test_rcm_renumbering_is_the_same_mesh_with_nearer_neighbours(tmp_path):
    """Reverse Cuthill-McKee renumbering (bench/cfd.py measures its effect on the residual) only
    relabels: cell for cell, the residual of a state and the wall force are the original's, and
    a face's two cells are nearer in index."""
    msh = generate_mesh(Shape("circle"), tmp_path / "c.msh", SMALL)
    a, b = read_mesh(msh), read_mesh(msh, renumber=True)
    assert (a.n_cells, a.n_interior, a.n_boundary) == (b.n_cells, b.n_interior, b.n_boundary)
    ia, ib = np.lexsort(a.centroid.T), np.lexsort(b.centroid.T)          # same cells by centroid
    np.testing.assert_allclose(a.centroid[ia], b.centroid[ib], atol=1e-12)
    b_of_a = np.empty(a.n_cells, int)
    b_of_a[ia] = ib
    cond = FlowConditions(100.0, 0.2)
    rng = np.random.default_rng(3)
    u = np.asarray(freestream(a.n_cells, cond)) * (1 + 0.01 * rng.standard_normal((4, a.n_cells)))
    ub = np.empty_like(u)
    ub[:, b_of_a] = u
    ra, fa = make_residual(mesh_arrays(a, np.float64, np), cond, xp=np)(u)
    rb, fb = make_residual(mesh_arrays(b, np.float64, np), cond, xp=np)(ub)
    np.testing.assert_allclose(rb[:, b_of_a], ra, rtol=1e-9, atol=1e-12 * np.abs(ra).max())
    np.testing.assert_allclose(fb, fa, rtol=1e-9)
    span = lambda m: np.mean(np.abs(m.face_left[: m.n_interior] - m.face_right[: m.n_interior]))
    assert span(b) < 0.5 * span(a)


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


def test_cylinder_re40_steady_newton_converges(cyl):
    """A coarse steady Re-40 cylinder (~2k cells) by pseudo-transient continuation with Newton: the
    residual falls by 1e8 within a few tens of pseudo-steps and C_D is near the published 1.52-1.57
    (the explicit local-time-stepping solve is still oscillating by +-0.5 in C_D after 4,000 iterations
    at Mach 0.1 on this mesh: the reason the implicit solver exists)."""
    h = run(cyl, 40.0, SolverSettings(steady=True, scheme="implicit", tol=1e-8, force_tol=1e-6))
    assert h.converged and h.residual[-1] / h.residual[0] < 1e-8 and h.steps < 60
    assert abs(h.cd[-1] - h.cd[-2]) < 1e-6
    assert 1.4 < h.cd[-1] < 1.8, h.cd[-1]
    assert abs(h.cl[-1]) < 0.02


def test_implicit_jacobian_is_the_residuals(cyl):
    """The coloured-JVP Jacobian equals JAX's own Jacobian-vector product in random directions."""
    import scipy.sparse as sp

    from leeway.cfd.implicit import jacobian_pattern, make_iteration_matrix

    cond = FlowConditions(100.0, 0.1)
    res = make_residual(mesh_arrays(cyl), cond)
    rng = np.random.default_rng(0)
    u = freestream(cyl.n_cells, cond) * (1 + 1e-2 * jnp.asarray(rng.standard_normal((4, cyl.n_cells))))
    pat = jacobian_pattern(cyl)
    assert pat.n_colours < 40
    vals = make_iteration_matrix(lambda x: res(x)[0], pat)(u, jnp.zeros((4, cyl.n_cells)))
    jac = -sp.csr_matrix((np.asarray(vals), pat.indices, pat.indptr), shape=(4 * cyl.n_cells,) * 2)
    for _ in range(3):
        d = rng.standard_normal((4, cyl.n_cells))
        jv = np.asarray(jax.jvp(lambda x: res(x)[0], (u,), (jnp.asarray(d),))[1])
        np.testing.assert_allclose(jac @ d.T.ravel(), jv.T.ravel(), rtol=0, atol=1e-9 * np.abs(jv).max())


def test_padded_jacobian_equals_the_meshs_own_and_is_compiled_once(cyl):
    """The Jacobian on the mesh padded to bucketed sizes (inert cells and faces) equals the one on
    the mesh itself, with and without a frozen limiter; a second mesh in the same buckets reuses
    the compilation."""
    from leeway.cfd import implicit
    from leeway.cfd.implicit import iteration_matrix, jacobian_pattern, make_iteration_matrix

    cond = FlowConditions(40.0, 0.1)
    res = make_residual(mesh_arrays(cyl), cond)
    rng = np.random.default_rng(1)
    u = freestream(cyl.n_cells, cond) * (1 + 1e-2 * jnp.asarray(rng.standard_normal((4, cyl.n_cells))))
    d = jnp.asarray(rng.uniform(1, 2, (4, cyl.n_cells)))
    pat = jacobian_pattern(cyl)
    for phi in (None, res.limiter(u)):
        ref = make_iteration_matrix(lambda x, phi=phi: res(x, phi)[0], pat)(u, d)
        got = iteration_matrix(res, pat, phi)(u, d)
        np.testing.assert_allclose(got, np.asarray(ref), rtol=1e-12, atol=1e-12 * float(np.abs(ref).max()))
    before = implicit._padded_values._cache_size()
    other = make_residual(mesh_arrays(cyl), FlowConditions(30.0, 0.1))   # another Re: an argument, not a constant
    iteration_matrix(other, pat)(u, d)
    assert implicit._padded_values._cache_size() == before


def test_bdf2_matches_the_explicit_reference(cyl):
    """Re 100 from the same start: BDF2 at dt = 0.005 t* (about 7x the explicit step) follows SSP-RK3
    at the acoustic CFL through the acoustic start-up (the C_D history over t/t* = 1-3 within 1 %)."""
    s = dict(t_end=3.0, mach=0.2, perturbation=0.3)
    e = run(cyl, 100.0, SolverSettings(scheme="explicit", chunk=100, **s))
    i = run(cyl, 100.0, SolverSettings(scheme="implicit", dt=0.005, newton_tol=1e-6, **s))
    assert i.steps == 600 and i.jacobians < 60 and i.stalled < 10
    window = (i.t >= 1.0) & (i.t <= 3.0)
    ref = np.interp(i.t[window], e.t, e.cd)
    assert np.abs(i.cd[window] - ref).max() < 0.01 * np.abs(ref).mean()


def test_divergence_is_reported(cyl):
    with pytest.raises(DivergenceError, match=r"circle-test: .*diverged|negative density"):
        run(cyl, 100.0, SolverSettings(t_end=20.0, cfl=40.0, chunk=20, scheme="explicit"), label="circle-test")
    with pytest.raises(DivergenceError, match=r"circle-test: the steady solve did not converge in 3 pseudo-steps "
                                              r"\(cfd.ptc_max_steps\): residual drop .* history"):
        run(cyl, 40.0, SolverSettings(steady=True, scheme="implicit", ptc_max_steps=3), label="circle-test")
    with pytest.raises(DivergenceError, match=r"circle-test: Newton did not converge in 1 iterations at step 1"):
        run(cyl, 100.0, SolverSettings(t_end=1.0, scheme="implicit", newton_max=1, newton_tol=1e-12),
            label="circle-test")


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


def test_case_store_solves_only_new_cases(tmp_path, monkeypatch):
    """An extended sweep reads the cases it has solved before from the store and solves only the new
    ones; a changed setting is a different case."""
    import leeway.cfd.sweep as sweep
    from leeway.cfd.store import CaseStore
    from leeway.params import Cfd

    spec = MeshSpec(h_wall=0.25, h_near=0.5, h_wake=0.8, h_far=3.0, wake_length=3, upstream=10, downstream=10,
                    lateral=10)
    meshes = [generate_mesh(Shape("circle", 1.0), tmp_path / f"m{i}.msh", spec) for i in range(3)]
    cfg = Cfd(steady_below_re=47.0)
    solved = []
    real_run_task = sweep.run_task

    def counting(task, c):
        solved.append(task.name)
        return real_run_task(task, c)

    class Immediate:   # the Dask client without processes: run the task in the submit call
        def __init__(self, *a, **k):
            pass

        def submit(self, fn, *args, **kw):
            from concurrent.futures import Future
            f = Future()
            f.set_result(fn(*args))
            return f

        def close(self):
            pass

    import dask.distributed
    monkeypatch.setattr(dask.distributed, "Client", Immediate)
    monkeypatch.setattr(dask.distributed, "LocalCluster", Immediate)
    monkeypatch.setattr(dask.distributed, "as_completed", lambda futs: list(futs))
    monkeypatch.setattr(sweep, "run_task", counting)
    store = CaseStore(tmp_path / "store")
    tasks = [sweep.Task(f"g{i}", Shape("circle"), 20.0 + i, str(m)) for i, m in enumerate(meshes)]
    first = sweep.run_sweep(tasks[:2], cfg, store=store)
    assert solved == ["g0", "g1"] and all(r["ok"] and not r["stored"] for r in first)
    solved.clear()
    second = sweep.run_sweep(tasks, cfg, store=store)
    assert solved == ["g2"] and [r["stored"] for r in second] == [True, True, False]
    assert float(second[0]["dataset"].cd_mean) == float(first[0]["dataset"].cd_mean)
    solved.clear()
    third = sweep.run_sweep(tasks[:1], cfg.model_copy(update={"steady_tol": 1e-9}), store=store)
    assert solved == ["g0"] and third[0]["ok"], third[0].get("reason")
    solved.clear()    # the same case twice in one sweep (a steady case ignores t_end): solved once
    twice = [sweep.Task("a", Shape("circle"), 25.0, str(meshes[0])),
             sweep.Task("b", Shape("circle"), 25.0, str(meshes[0]), cfg.model_copy(update={"t_end": 99.0}))]
    both = sweep.run_sweep(twice, cfg)
    assert solved == ["a"] and [r["name"] for r in both] == ["a", "b"]
    assert float(both[0]["dataset"].cd_mean) == float(both[1]["dataset"].cd_mean)
    assert len(store.keys()) == 4


def test_richardson_recovers_a_known_order_and_limit():
    from leeway.cfd.grid_study import richardson

    r = 2 ** 0.5
    exact, c = 1.5, 0.4
    vals = [exact + c * (r ** k) ** 2 for k in (2, 1, 0)]   # coarsest first, error ~ h^2
    rr = richardson(vals, r)
    assert rr.monotone and rr.order == pytest.approx(2.0, abs=1e-9)
    assert rr.extrapolated == pytest.approx(exact, abs=1e-9)
    assert rr.error_of(vals[0]) == pytest.approx(4 * c / exact)
    osc = richardson([1.0, 1.2, 1.1], r)          # oscillatory: the formal order, said so
    assert not osc.monotone and osc.order == 2.0
    with pytest.raises(ValueError, match="three meshes"):
        richardson([1.0, 1.1], r)
