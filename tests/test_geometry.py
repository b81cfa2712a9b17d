import math

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from hoi import geometry as g

torch.manual_seed(0)


def random_rotations(n, seed=0):
    return torch.as_tensor(Rotation.random(n, random_state=seed).as_matrix(), dtype=torch.float64)


# ---------------------------------------------------------------- rotations
def test_axis_angle_matches_scipy():
    aa = torch.randn(64, 3, dtype=torch.float64) * 1.5
    R = g.axis_angle_to_matrix(aa)
    ref = Rotation.from_rotvec(aa.numpy()).as_matrix()
    assert R.shape == (64, 3, 3)
    np.testing.assert_allclose(R.numpy(), ref, atol=1e-12)


def test_axis_angle_round_trip_including_near_zero_and_pi():
    aa = torch.randn(100, 3, dtype=torch.float64)
    aa = aa / aa.norm(dim=-1, keepdim=True) * torch.linspace(0, math.pi - 1e-6, 100, dtype=torch.float64)[:, None]
    back = g.matrix_to_axis_angle(g.axis_angle_to_matrix(aa))
    np.testing.assert_allclose(back.numpy(), aa.numpy(), atol=1e-6)
    tiny = torch.tensor([[1e-9, -2e-9, 3e-9]], dtype=torch.float64)
    np.testing.assert_allclose(g.matrix_to_axis_angle(g.axis_angle_to_matrix(tiny)).numpy(), tiny.numpy(), atol=1e-15)


def test_axis_angle_gradcheck_including_zero():
    aa = torch.randn(4, 3, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(g.axis_angle_to_matrix, (aa,))
    zero = torch.zeros(1, 3, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(g.axis_angle_to_matrix, (zero,))


def test_rot6d_round_trip_and_orthonormal():
    R = random_rotations(32)
    np.testing.assert_allclose(g.rot6d_to_matrix(g.matrix_to_rot6d(R)).numpy(), R.numpy(), atol=1e-12)
    M = g.rot6d_to_matrix(torch.randn(16, 6, dtype=torch.float64))
    eye = torch.eye(3, dtype=torch.float64).expand(16, 3, 3)
    np.testing.assert_allclose((M.transpose(1, 2) @ M).numpy(), eye.numpy(), atol=1e-12)
    assert torch.allclose(torch.linalg.det(M), torch.ones(16, dtype=torch.float64))


def test_geodesic_angle_against_scipy():
    R1, R2 = random_rotations(20, 1), random_rotations(20, 2)
    ref = (Rotation.from_matrix(R1.numpy()).inv() * Rotation.from_matrix(R2.numpy())).magnitude()
    np.testing.assert_allclose(g.geodesic_angle(R1, R2).numpy(), ref, atol=1e-7)


def test_rotation_bad_inputs():
    with pytest.raises(ValueError, match="shape"):
        g.axis_angle_to_matrix(torch.zeros(4, 2))
    with pytest.raises(ValueError, match="NaN"):
        g.axis_angle_to_matrix(torch.tensor([[float("nan"), 0.0, 0.0]]))
    with pytest.raises(ValueError, match="shape"):
        g.rot6d_to_matrix(torch.zeros(3, 5))


# ---------------------------------------------------------------- cameras
def test_project_naive_loop():
    X = torch.rand(5, 7, 3, dtype=torch.float64) + torch.tensor([0, 0, 1.0], dtype=torch.float64)
    K = torch.tensor([500.0, 480.0, 320.0, 240.0], dtype=torch.float64)
    uv = g.project(X, K)
    for b in range(5):
        for i in range(7):
            x, y, z = X[b, i].tolist()
            assert uv[b, i, 0].item() == pytest.approx(500 * x / z + 320)
            assert uv[b, i, 1].item() == pytest.approx(480 * y / z + 240)
    np.testing.assert_allclose(g.unproject(uv, X[..., 2], K).numpy(), X.numpy(), atol=1e-12)


def test_camera_centre_round_trip_and_maps_to_origin():
    R, T = random_rotations(10), torch.randn(10, 3, dtype=torch.float64)
    t = g.camera_centre(R, T)
    np.testing.assert_allclose(g.cam_T_from_centre(R, t).numpy(), T.numpy(), atol=1e-12)
    # the camera centre maps to the camera origin
    np.testing.assert_allclose(g.transform_points(t[:, None], R, T)[:, 0].numpy(), 0, atol=1e-12)


def test_look_at_centres_target_and_keeps_up():
    eye = torch.tensor([2.0, 1.0, -3.0], dtype=torch.float64)
    R = g.look_at(eye, torch.zeros(3, dtype=torch.float64))
    T = g.cam_T_from_centre(R, eye)
    p = g.transform_points(torch.zeros(1, 3, dtype=torch.float64), R, T)[0]
    assert p[0].abs() < 1e-12 and p[1].abs() < 1e-12 and p[2] > 0
    up = g.transform_points(torch.tensor([[0, 1.0, 0]], dtype=torch.float64), R, T)[0]
    assert up[1] < 0  # world up projects to image up (negative v)
    assert torch.allclose(torch.linalg.det(R), torch.tensor(1.0, dtype=torch.float64))


def test_intrinsics_validation():
    with pytest.raises(ValueError):
        g.Intrinsics(-1, 1, 0, 0, 10, 10)
    with pytest.raises(ValueError):
        g.Intrinsics(1, 1, 0, 0, 0, 10)
    K = g.Intrinsics.from_fov(60, 640, 480)
    assert K.fx == pytest.approx(320 / math.tan(math.radians(30)))


# ---------------------------------------------------------------- 2.5D and ray distances
def _random_scene(batch=4, n=9, seed=0):
    gen = torch.Generator().manual_seed(seed)
    X = torch.randn(batch, n, 3, generator=gen, dtype=torch.float64) * 0.5
    R = random_rotations(batch, seed)
    T = torch.tensor([0.0, 0.0, 4.0], dtype=torch.float64).expand(batch, 3) + 0.1 * torch.randn(
        batch, 3, generator=gen, dtype=torch.float64
    )
    K = torch.tensor([600.0, 620.0, 256.0, 250.0], dtype=torch.float64)
    return X, R, T, K


def test_25d_round_trip_rays_pass_through_points():
    X, R, T, K = _random_scene()
    uv = g.project(g.transform_points(X, R, T), K)
    item = g.pixels_to_25d(uv, K, R, T)
    assert item.shape == (4, 10, 3)
    np.testing.assert_allclose(item[:, -1].numpy(), g.camera_centre(R, T).numpy(), atol=1e-12)
    np.testing.assert_allclose(item[:, :-1].norm(dim=-1).numpy(), 1.0, atol=1e-12)
    np.testing.assert_allclose(g.rays_point_distance(item, X).numpy(), 0.0, atol=1e-9)
    # from 3D points + the same camera centre: the same item
    np.testing.assert_allclose(g.points_to_25d(X, item[:, -1]).numpy(), item.numpy(), atol=1e-9)


def test_ray_distance_closed_form_cases():
    d = lambda *v: torch.nn.functional.normalize(torch.tensor(v, dtype=torch.float64), dim=0)
    # two lines through one point: distance 0
    p = torch.tensor([1.0, 2.0, 3.0], dtype=torch.float64)
    t1, t2 = torch.zeros(3, dtype=torch.float64), torch.tensor([5.0, 0.0, 0.0], dtype=torch.float64)
    a = torch.stack([torch.nn.functional.normalize(p - t1, dim=0), t1])
    b = torch.stack([torch.nn.functional.normalize(p - t2, dim=0), t2])
    assert g.ray_distance(a, b).item() == pytest.approx(0.0, abs=1e-12)
    # skew lines x-axis at z=0 and y-axis at z=2: distance 2
    a = torch.stack([d(1, 0, 0), torch.tensor([0, 0, 0.0], dtype=torch.float64)])
    b = torch.stack([d(0, 1, 0), torch.tensor([0, 0, 2.0], dtype=torch.float64)])
    assert g.ray_distance(a, b).item() == pytest.approx(2.0)
    # parallel lines 3 apart (fallback), and identical lines
    a = torch.stack([d(0, 0, 1), torch.tensor([0, 0, 0.0], dtype=torch.float64)])
    b = torch.stack([d(0, 0, 1), torch.tensor([3.0, 0, 7.0], dtype=torch.float64)])
    assert g.ray_distance(a, b).item() == pytest.approx(3.0)
    assert g.ray_distance(a, a).item() == pytest.approx(0.0, abs=1e-12)


def _naive_distance(a, b, eps=1e-6):
    a, b = a.numpy(), b.numpy()
    ta, tb, out = a[-1], b[-1], []
    for da, db in zip(a[:-1], b[:-1]):
        c = np.cross(da, db)
        if np.linalg.norm(c) > eps:
            out.append(abs(np.dot(ta - tb, c)) / np.linalg.norm(c))
        else:
            out.append(np.linalg.norm(np.cross(tb - ta, da)))
    return float(np.mean(out))


def test_pairwise_ray_distance_against_naive_loop():
    X, R, T, K = _random_scene(batch=6, n=5)
    items = g.pixels_to_25d(g.project(g.transform_points(X, R, T), K), K, R, T)
    other = g.points_to_25d(X.flip(0) + 0.1, torch.randn(6, 3, dtype=torch.float64) * 3)
    D = g.pairwise_ray_distance(items, other, block=4)
    assert D.shape == (6, 6)
    for i in range(6):
        for j in range(6):
            assert D[i, j].item() == pytest.approx(_naive_distance(items[i], other[j]), rel=1e-9, abs=1e-12)
    # symmetric
    np.testing.assert_allclose(
        g.pairwise_ray_distance(items, items).numpy(), g.pairwise_ray_distance(items, items).T.numpy(), atol=1e-12
    )


def test_ray_distance_gradients_finite():
    X, R, T, K = _random_scene(batch=2, n=4)
    X.requires_grad_(True)
    a = g.points_to_25d(X, torch.tensor([[0, 0, -4.0], [1, 0, -4.0]], dtype=torch.float64))
    b = g.points_to_25d(X.detach() + 0.05, torch.tensor([[3.0, 0, 0], [0, 3.0, 0]], dtype=torch.float64))
    g.ray_distance(a, b).sum().backward()
    assert torch.isfinite(X.grad).all() and X.grad.abs().sum() > 0


def test_ray_distance_bad_inputs():
    with pytest.raises(ValueError, match="same number"):
        g.ray_distance(torch.zeros(5, 3), torch.zeros(4, 3))
    with pytest.raises(ValueError, match="NaN"):
        g.pixels_to_25d(torch.tensor([[float("nan"), 0.0]]), torch.tensor([1.0, 1, 0, 0]), torch.eye(3), torch.zeros(3))
