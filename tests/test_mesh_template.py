"""Tests of hoi.objects.mesh_template: templates from a dataset's meshes (BEHAVE's), template files, and their
lookup by load_template."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import hoi.objects as objects
from hoi.objects import TEMPLATES_ENV, load_template, read_template, save_template, template_from_mesh
from hoi.objects.mesh_template import detect_symmetry, read_mesh


def _mesh(m: trimesh.Trimesh):
    V = np.asarray(m.vertices, dtype=np.float64)
    return V - V.mean(0), np.asarray(m.faces, dtype=np.int64)


def _naive_fps(V, n):
    """Farthest-point sampling written out: start at the vertex farthest from the mean, then repeatedly the vertex
    whose distance to the nearest picked one is largest."""
    picked = [max(range(len(V)), key=lambda i: np.linalg.norm(V[i] - V.mean(0)))]
    while len(picked) < n:
        picked.append(max(range(len(V)), key=lambda i: min(np.linalg.norm(V[i] - V[j]) for j in picked)))
    return picked


def test_a_ball_is_spherical_with_one_centre_keypoint():
    V, F = _mesh(trimesh.creation.icosphere(subdivisions=3, radius=0.12))
    t = template_from_mesh("ball", V, F)
    assert t.symmetry.spherical
    assert t.keypoint_names == ("center",) and np.allclose(t.keypoints[0], 0.0, atol=1e-9)
    assert t.typical_size == pytest.approx(0.24, rel=0.02)


def test_a_cylinder_has_its_axis_and_keypoints_on_it():
    m = trimesh.creation.cylinder(radius=0.15, height=0.6, sections=48)
    R = trimesh.transformations.rotation_matrix(0.7, [1, 1, 0])
    m.apply_transform(R)
    V, F = _mesh(m)
    t = template_from_mesh("bin", V, F)
    true_axis = R[:3, :3] @ np.array([0.0, 0.0, 1.0])
    assert t.symmetry.kind == "continuous"
    assert abs(abs(t.symmetry.axis @ true_axis) - 1) < 1e-6
    kp = t.keypoints
    assert sorted(np.round(np.abs(kp @ t.symmetry.axis), 3)) == pytest.approx([0.3, 0.3], abs=0.01)
    off_axis = kp - np.outer(kp @ t.symmetry.axis, t.symmetry.axis)
    assert np.linalg.norm(off_axis, axis=1).max() < 1e-3  # on the axis: turning the object keeps them


def test_a_box_has_no_continuous_symmetry_and_fps_keypoints():
    V, F = _mesh(trimesh.creation.box(extents=[0.5, 0.3, 0.2]).subdivide().subdivide())
    rng = np.random.default_rng(0)
    V = V + 1e-4 * rng.standard_normal(V.shape)  # break ties between equally far corners
    t = template_from_mesh("box", V, F, n_keypoints=5)
    assert t.symmetry.kind == "none" and t.num_keypoints == 5
    seeds = _naive_fps(V, 5)
    m = max(3, len(V) // 20)
    for k, s in enumerate(seeds):
        near = np.argsort(np.linalg.norm(V - V[s], axis=1))[:m]
        np.testing.assert_allclose(t.keypoints[k], V[near].mean(0), atol=1e-12)
        # parts are the Voronoi cells of the seeds
        assert t.vertex_part[s] == k
    assert set(t.contact_regions) == {"surface"} and len(t.contact_regions["surface"]) == len(V)


def test_symmetry_detection_rejects_a_slightly_oval_cylinder():
    m = trimesh.creation.cylinder(radius=0.15, height=0.6, sections=48)
    m.apply_scale([1.0, 1.3, 1.0])
    V, F = _mesh(m)
    assert detect_symmetry(V, F).kind == "none"


def test_template_file_round_trip_and_refusals(tmp_path):
    V, F = _mesh(trimesh.creation.cylinder(radius=0.1, height=0.5, sections=24))
    t = template_from_mesh("bin", V, F, source="bin.ply")
    p = save_template(t, tmp_path / "bin.npz")
    u = read_template(p)
    for k in ("vertices", "faces", "vertex_part", "face_part", "keypoint_permutations", "keypoints"):
        np.testing.assert_array_equal(getattr(u, k), getattr(t, k))
    assert (u.name, u.keypoint_names, u.part_names, u.symmetry.kind) == (
        t.name,
        t.keypoint_names,
        t.part_names,
        t.symmetry.kind,
    )
    np.testing.assert_allclose(u.symmetry.axis, t.symmetry.axis)
    np.savez(tmp_path / "evil.npz", meta=np.array([{"format": "x"}], dtype=object))
    with pytest.raises(ValueError, match="evil.npz: not an object template"):
        read_template(tmp_path / "evil.npz")
    (tmp_path / "broken.ply").write_text("ply\nformat nonsense\n")
    with pytest.raises(ValueError, match="broken.ply"):
        read_mesh(tmp_path / "broken.ply")


def test_load_template_prefers_the_datasets_template_file(tmp_path, monkeypatch):
    V, F = _mesh(trimesh.creation.icosphere(subdivisions=2, radius=0.35))  # a yoga-ball-sized "basketball"
    save_template(template_from_mesh("basketball", V, F), tmp_path / "basketball.npz")
    save_template(template_from_mesh("yogaball", V, F), tmp_path / "yogaball.npz")
    packaged = load_template("basketball")
    with pytest.raises(ValueError, match="unknown object category 'yogaball'"):
        load_template("yogaball")
    monkeypatch.setenv(TEMPLATES_ENV, str(tmp_path))
    assert load_template("yogaball").typical_size == pytest.approx(0.7, rel=0.02)
    assert load_template("basketball").typical_size == pytest.approx(0.7, rel=0.02)
    assert load_template("basketball").typical_size != packaged.typical_size
    with pytest.raises(ValueError, match=f"template file <category>.npz in {tmp_path}"):
        load_template("chairwood")
    monkeypatch.delenv(TEMPLATES_ENV)
    objects.load_template.cache_clear()
    assert load_template("basketball").typical_size == packaged.typical_size
