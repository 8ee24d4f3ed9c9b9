"""Coefficient CNNs: shapes, overfitting, determinism, image checks, object silhouettes."""

import numpy as np
import pytest

from leeway.cfd.geometry import Shape, outline, rasterise
from leeway.models.coefficients.cnn import build
from leeway.models.coefficients.silhouettes import characteristic_length, normalised_silhouette, object_image
from leeway.models.coefficients.train import ImageError, TrainConfig, check_images, load_weights, save_weights, train

SMALL = 32  # the architecture is size-agnostic; small images keep the suite fast


def shapes_dataset(n, size=SMALL, seed=0):
    rng = np.random.default_rng(seed)
    fams = ["ellipse", "square", "triangle", "rectangle"]
    imgs, y = [], []
    for i in range(n):
        s = Shape(fams[i % 4], rng.uniform(0.7, 1.3), rng.uniform(0, 180), 0.5 if fams[i % 4] != "square" else 1.0)
        imgs.append(rasterise(outline(s), size, 2.5))
        y.append([1.0 + s.size, np.sin(np.deg2rad(2 * s.angle_deg)) * 0.3])
    return check_images(np.stack(imgs), size), np.asarray(y, np.float32)


@pytest.mark.parametrize("variant", ["lightweight_cnn", "cnn_attention_1", "cnn_attention_2",
                                     "cnn_attention_4", "cnn_attention_8"])
def test_output_shapes(variant):
    x, _ = shapes_dataset(3)
    assert build(variant, 0, SMALL)(x).shape == (3, 2)


def test_paper_sized_feature_map():
    from leeway.models.coefficients.cnn import feature_shape
    assert feature_shape(128) == (14, 14, 32)
    assert build("lightweight_cnn", 0, 128)(np.zeros((1, 128, 128, 1), np.float32)).shape == (1, 2)


@pytest.mark.parametrize("variant", ["lightweight_cnn", "cnn_attention_2"])
def test_fast_convolution_and_pooling_equal_flax(variant):
    """The custom-gradient convolution and the reshape pooling give Flax's outputs and gradients
    (odd image size: 'VALID' pooling drops the last row and column)."""
    import jax
    import jax.numpy as jnp
    from flax import nnx

    x, y = shapes_dataset(3, size=37)
    out, grads = {}, {}
    for fast in (False, True):
        gd, st = nnx.split(build(variant, 0, 37, fast=fast))
        loss = lambda s, gd=gd: jnp.mean((nnx.merge(gd, s)(x) - y) ** 2)
        out[fast] = np.asarray(nnx.merge(gd, st)(x))
        grads[fast] = jax.tree.leaves(jax.grad(loss)(st))
    np.testing.assert_allclose(out[True], out[False], rtol=1e-5, atol=1e-6)
    for a, b in zip(grads[True], grads[False]):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-3, atol=1e-6 * float(np.abs(b).max()))


def test_fast_trainer_equals_the_reference_trainer():
    """The fast trainer (XLA's convolution without YNNPACK, the one-pass pooling gradient, no host
    round trip per batch, the partial last batch included) does the same optimisation as the
    reference loop; its training metrics are over each batch's predictions before its update
    (Keras's), so the first epoch's equal the untrained model's on the training images."""
    from leeway.models.coefficients.cnn import build
    from leeway.models.coefficients.train import predict

    x, y = shapes_dataset(9)
    cfg = TrainConfig(max_epochs=4, patience=10, batch_size=4, seed=1)
    a = train("lightweight_cnn", x, y, cfg, np.arange(7), np.arange(7, 9))
    b = train("lightweight_cnn", x, y, cfg, np.arange(7), np.arange(7, 9), fast=False)
    for k in ("val_mse", "val_mae"):
        np.testing.assert_allclose(a.history[k], b.history[k], rtol=2e-3)
    assert a.best_epoch == b.best_epoch
    # one batch per epoch: epoch 1's training metrics are the untrained model's on those images
    one = train("lightweight_cnn", x, y, TrainConfig(max_epochs=2, patience=10, batch_size=7, seed=1),
                np.arange(7), np.arange(7, 9))
    err = predict(build("lightweight_cnn", 1, x.shape[1]), x[:7], one.mean, one.std) - y[:7]
    np.testing.assert_allclose(one.history["train_mse"][0], np.mean(err ** 2), rtol=1e-5)
    np.testing.assert_allclose(one.history["train_mae"][0], np.mean(np.abs(err)), rtol=1e-5)
    assert one.history["train_mse"][1] != one.history["train_mse"][0]


@pytest.mark.xla_optimized           # a few hundred training steps: the optimised program repays its compile
def test_lightweight_cnn_overfits_eight_images():
    x, y = shapes_dataset(8)
    idx = np.arange(8)
    res = train("lightweight_cnn", x, y, TrainConfig(max_epochs=300, patience=1000, batch_size=8),
                train_idx=idx, val_idx=idx)
    assert res.history["train_mse"][0] > 100 * res.metrics["val_mse"]
    assert res.metrics["val_mse"] < 1e-3


def test_early_stopping_restores_best_and_same_seed_same_weights(tmp_path):
    x, y = shapes_dataset(12)
    cfg = TrainConfig(max_epochs=25, patience=5, batch_size=4, seed=3)
    a = train("cnn_attention_2", x, y, cfg)
    b = train("cnn_attention_2", x, y, cfg)
    save_weights(a.model, tmp_path / "a.npz")
    save_weights(b.model, tmp_path / "b.npz")
    wa, wb = np.load(tmp_path / "a.npz"), np.load(tmp_path / "b.npz")
    assert all(np.array_equal(wa[k], wb[k]) for k in wa.files)
    best = int(np.argmin(a.history["val_mse"]))
    assert a.metrics["best_epoch"] == best + 1
    assert a.metrics["val_mse"] == pytest.approx(a.history["val_mse"][best], rel=1e-5)
    m = build("cnn_attention_2", 99, SMALL)
    load_weights(m, tmp_path / "a.npz")
    np.testing.assert_allclose(np.asarray(m(x[:2])), np.asarray(a.model(x[:2])), rtol=1e-6)


def test_malformed_images_are_refused():
    good = np.zeros((SMALL, SMALL), np.uint8)
    good[10:20, 10:20] = 255
    assert check_images(good, SMALL).shape == (1, SMALL, SMALL, 1)
    with pytest.raises(ImageError, match="size 31x32; expected 32x32"):
        check_images(good[:, :31], SMALL)
    with pytest.raises(ImageError, match="3 colour channels"):
        check_images(np.stack([good] * 3, axis=-1)[None], SMALL)
    with pytest.raises(ImageError, match="empty"):
        check_images(np.zeros((SMALL, SMALL)), SMALL)


def test_object_images_are_like_cfd_images(objects):
    for obj in objects:
        img = object_image(obj, 1.0, 0.0, 128, 2.5)
        ys, xs = np.nonzero(img > 127)
        assert abs(xs.mean() - 63.5) < 2 and abs(ys.mean() - 63.5) < 2  # centred
        assert (xs.max() - xs.min() + 1) == pytest.approx(128 / 2.5, abs=3)  # longest chord = 1 L_ref
        assert np.isin(img, (0, 255)).mean() > 0.95  # binary-like
    poly = normalised_silhouette(objects[2].silhouette_m, 1.3, 30.0)
    assert characteristic_length(poly) == pytest.approx(1.3)
