"""The pipeline on an analytic scene whose answer is known.

The learned model is replaced by `KnownSceneModel`, a test double that renders the exact
geometry (see perception_scene.py): these tests check what the pipeline adds (rays, metric
back-projection, fusion, clean-up, native-resolution masks, tracking, input checks).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from perception_scene import SCENE_BOX, SEPARATED, KnownSceneModel, Sphere, frame_set, ring_cameras
from slotlifter_node.frames import FrameSet
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.rig import load_rig
from slotlifter_node.model.presets import PRESETS
from slotlifter_node.perception import Perception, PerceptionConfig, PerceptionInputError
from slotlifter_node.perception.mask_refinement import MaskRefinement
from slotlifter_node.perception.rendering import RayInterval, SurfaceSampling, render_views, render_views_surface_guided
from slotlifter_node.perception.surface_masks import SurfaceMasks

PRESET = PRESETS["tabletop-small"]


def surface_error(points: np.ndarray, sphere) -> np.ndarray:
    return np.abs(np.linalg.norm(points - sphere.center, axis=1) - sphere.radius)


def match_objects(result, truth_instance: dict[str, np.ndarray]):
    """Sphere index (1..n) -> the object whose masks overlap its ground truth most."""
    matched = {}
    for obj in result.objects:
        overlap = np.zeros(len(SEPARATED) + 1)
        for name, mask in obj.masks.items():
            overlap += np.bincount(truth_instance[name][mask] + 1, minlength=len(SEPARATED) + 2)[1:]
        matched[int(np.argmax(overlap[1:]) + 1)] = obj
    return matched


@pytest.fixture
def scene():
    cameras = ring_cameras(96)
    return KnownSceneModel(SEPARATED), cameras


@pytest.mark.parametrize(
    "sampling, measured_depth, drop_depth",
    [(None, False, ()), (SurfaceSampling(8, background_skip=0.9), False, ()), (None, True, ()), (None, True, ("cam0", "cam2"))],
    ids=["one pass", "fast two-pass", "measured depth", "measured depth, two cameras without"],
)
def test_clouds_land_on_the_true_surfaces(scene, sampling, measured_depth, drop_depth):
    """Also with the table filled in from the coarse pass (its points must stay on the table), and
    with measured depth, where cameras that deliver none fall back to the rendered depth."""
    model, cameras = scene
    frames, truth = frame_set(SEPARATED, cameras)
    for name in drop_depth:
        frames = broken(frames, name, depth=None)
    config = PerceptionConfig(surface_sampling=sampling, use_measured_depth=measured_depth)
    result = Perception(model, PRESET, config, SCENE_BOX).process(frames)

    matched = match_objects(result, truth)
    assert sorted(matched) == [1, 2, 3] and len(result.objects) == 3
    for index, obj in matched.items():
        sphere = SEPARATED[index - 1]
        assert obj.points.dtype == np.float32 and len(obj.points) > 50
        assert np.percentile(surface_error(obj.points, sphere), 95) < 0.002
        # the cameras see every side from above, so the cloud spans the sphere's diameter in x and y
        horizontal = np.ptp(obj.points[:, :2], axis=0)
        assert np.all(np.abs(horizontal - 2 * sphere.radius) < 0.012)
        assert np.all(np.median(obj.colors, axis=0) == sphere.colour)  # edge pixels mix with the table
        assert obj.visible_cameras == tuple(c.name for c in cameras)
        assert 0.0 < obj.confidence <= 1.0 and np.all(obj.point_confidence > 0)
    assert result.background is not None and result.background.track_id == 0
    assert np.abs(result.background.points[:, 2]).max() < 0.002
    assert set(result.timings) == {"encode", "render", "postprocess"}


def mean_mask_iou(result, truth: dict[str, np.ndarray]) -> float:
    matched = match_objects(result, truth)
    return float(np.mean([(m & (truth[n] == i)).sum() / (m | (truth[n] == i)).sum() for i, obj in matched.items() for n, m in obj.masks.items()]))


def test_measured_depth_takes_the_table_out_of_masks_that_bleed_onto_it():
    """The double's masks are those of spheres 1.5 cm too large; depth says where the table is."""
    cameras = ring_cameras(96)
    frames, truth = frame_set(SEPARATED, cameras)
    model = KnownSceneModel(tuple(dataclasses.replace(s, radius=s.radius + 0.015) for s in SEPARATED))
    bleeding = Perception(model, PRESET, PerceptionConfig(use_measured_depth=False), SCENE_BOX).process(frames)
    refined = Perception(model, PRESET, PerceptionConfig(), SCENE_BOX).process(frames)

    assert mean_mask_iou(bleeding, truth) < 0.6 and mean_mask_iou(refined, truth) > 0.85
    for index, obj in match_objects(refined, truth).items():
        assert np.percentile(surface_error(obj.points, SEPARATED[index - 1]), 95) < 0.002
    assert refined.background is not None and np.abs(refined.background.points[:, 2]).max() < 0.002
    assert all((labels[truth[name] == 0] == 0).mean() > 0.99 for name, labels in refined.labels.items())


def test_mask_refinement_takes_the_bleed_out_of_masks_from_rgb_alone():
    """The same too-large spheres, no depth read: the camera images' colour edges pull the masks back."""
    cameras = ring_cameras(96)
    frames, truth = frame_set(SEPARATED, cameras)
    model = KnownSceneModel(tuple(dataclasses.replace(s, radius=s.radius + 0.015) for s in SEPARATED))
    rgb_only = PerceptionConfig(use_measured_depth=False)
    bleeding = Perception(model, PRESET, rgb_only, SCENE_BOX).process(frames)
    refined = Perception(model, PRESET, dataclasses.replace(rgb_only, mask_refinement=MaskRefinement()), SCENE_BOX).process(frames)
    assert mean_mask_iou(bleeding, truth) < 0.6 and mean_mask_iou(refined, truth) > 0.8


def test_masks_at_the_measured_surface_see_past_what_the_model_wrongly_puts_in_front():
    """The double also holds a ghost: a sphere floating between cam0 and sphere 3 that no depth
    image shows. Along whole rays cam0 sees the ghost over sphere 3; on the segments around the
    measured surfaces it sees sphere 3 (slots only: no depth segments)."""
    cameras = ring_cameras(96)
    frames, truth = frame_set(SEPARATED, cameras)
    ghost = Sphere(0.215, 0.125, 0.03, (0, 0, 0), lift=0.235)
    model = KnownSceneModel(SEPARATED + (ghost,))
    slots_only = PerceptionConfig(depth_segments=False, surface_sampling=None)
    whole = Perception(model, PRESET, slots_only, SCENE_BOX).process(frames)
    at_surface = Perception(model, PRESET, dataclasses.replace(slots_only, surface_masks=SurfaceMasks()), SCENE_BOX).process(frames)

    def sphere_3_iou(result) -> float:
        mask, expected = match_objects(result, truth)[3].masks["cam0"], truth["cam0"] == 3
        return (mask & expected).sum() / (mask | expected).sum()

    assert sphere_3_iou(whole) < 0.7 and sphere_3_iou(at_surface) > 0.9
    assert any(obj.slot == 4 for obj in whole.objects) and not any(obj.slot == 4 for obj in at_surface.objects)


def test_native_masks_match_the_truth_and_labels_carry_track_ids(scene):
    model, cameras = scene
    frames, truth = frame_set(SEPARATED, cameras)
    result = Perception(model, PRESET, PerceptionConfig(render_size=(48, 48)), SCENE_BOX).process(frames)

    for index, obj in match_objects(result, truth).items():
        for name, mask in obj.masks.items():
            assert mask.shape == (96, 96)
            expected = truth[name] == index
            assert (mask & expected).sum() / (mask | expected).sum() > 0.8
            assert np.all(result.labels[name][mask] == obj.track_id)
    for name, labels in result.labels.items():
        # at object borders the upsampled masks may spill over by a pixel, no more
        assert labels.dtype == np.uint16 and np.mean(labels[truth[name] <= 0] != 0) < 0.02


def test_bilinear_probability_upsampling_beats_nearest_label_upsampling(scene):
    """At a 4x lower render resolution, resampled probabilities still trace the object outline."""
    model, cameras = scene
    frames, truth = frame_set(SEPARATED, cameras)
    result = Perception(model, PRESET, PerceptionConfig(render_size=(24, 24)), SCENE_BOX).process(frames)
    obj = match_objects(result, truth)[3]
    mask, expected = obj.masks["cam0"], truth["cam0"] == 3
    blocky = np.kron(mask[2::4, 2::4], np.ones((4, 4), dtype=bool))  # what nearest-neighbour labels give
    iou = lambda a: (a & expected).sum() / (a | expected).sum()  # noqa: E731
    assert iou(mask) > iou(blocky)


def test_ids_stay_put_when_nothing_moves_even_if_slots_are_shuffled(scene):
    model, cameras = scene
    perception = Perception(model, PRESET, PerceptionConfig(), SCENE_BOX)
    rng = np.random.default_rng(0)
    ids_per_sphere = []
    for sequence in range(4):
        frames, truth = frame_set(SEPARATED, cameras, sequence)
        result = perception.process(frames)
        ids_per_sphere.append({index: obj.track_id for index, obj in match_objects(result, truth).items()})
        model.slot_of_instance = np.concatenate([[0], rng.permutation(np.arange(1, 8))[: len(SEPARATED)]])
    assert all(ids == ids_per_sphere[0] for ids in ids_per_sphere)
    assert sorted(ids_per_sphere[0].values()) == [1, 2, 3]


def test_a_missing_camera_is_tolerated_and_reported(scene):
    model, cameras = scene
    frames, truth = frame_set(SEPARATED, cameras)
    partial = FrameSet({k: v for k, v in frames.frames.items() if k != "cam2"}, frames.expected_cameras, 0, 0)
    result = Perception(model, PRESET, PerceptionConfig(), SCENE_BOX).process(partial)
    assert result.missing_cameras == ("cam2",)
    assert set(result.labels) == {"cam0", "cam1", "cam3"}
    assert len(result.objects) == 3


def test_images_of_another_size_are_resized_with_their_intrinsics(scene):
    """Cameras calibrated at 96x96 deliver 72x72 images: masks come back at 72x72, clouds still fit."""
    model, cameras = scene
    frames, _ = frame_set(SEPARATED, cameras)
    small_cameras = [c.resized(72, 72) for c in cameras]
    _, small_truth = frame_set(SEPARATED, small_cameras)
    shrunk = FrameSet(
        {name: dataclasses.replace(f, image=f.image[::4, ::4].repeat(3, 0).repeat(3, 1)) for name, f in frames.frames.items()},
        frames.expected_cameras,
        0,
        0,
    )
    result = Perception(model, PRESET, PerceptionConfig(), SCENE_BOX).process(shrunk)
    for index, obj in match_objects(result, small_truth).items():
        assert all(mask.shape == (72, 72) for mask in obj.masks.values())
        assert np.percentile(surface_error(obj.points, SEPARATED[index - 1]), 95) < 0.002


def test_warm_start_passes_the_previous_slots(scene):
    model, cameras = scene
    perception = Perception(model, PRESET, PerceptionConfig(warm_start=True), SCENE_BOX)
    perception.process(frame_set(SEPARATED, cameras, 0)[0])
    assert model.last_init_slots is None
    perception.process(frame_set(SEPARATED, cameras, 1)[0])
    assert model.last_init_slots is not None and model.last_init_slots.shape == (1, model.num_slots, 4)


def broken(frames: FrameSet, name: str, **changes) -> FrameSet:
    frame = dataclasses.replace(frames.frames[name], **changes)
    return FrameSet({**frames.frames, name: frame}, frames.expected_cameras, frames.stamp_ns, frames.sequence)


def test_bad_inputs_raise_errors_that_name_the_camera_and_leave_the_pipeline_usable(scene):
    model, cameras = scene
    frames, _ = frame_set(SEPARATED, cameras)
    perception = Perception(model, PRESET, PerceptionConfig(), SCENE_BOX)
    nan_image = frames.frames["cam1"].image.astype(np.float32) / 255
    nan_image[3, 4, 1] = np.nan
    good = cameras[2]
    bad_pose_camera = Camera(good.name, good.width, good.height, good.K, good.cam_to_world.copy())
    bad_pose_camera.cam_to_world[0, 3] = np.inf  # Camera checks at construction; a buffer can still go bad later
    cases = {
        "NaN or infinite pixels": broken(frames, "cam1", image=nan_image),
        "cam_to_world contains NaN": broken(frames, "cam2", camera=bad_pose_camera),
        "(H, W, 3) RGB": broken(frames, "cam3", image=np.zeros((96, 96, 4), np.uint8)),
        "no camera frames": FrameSet({}, frames.expected_cameras, 0, 0),
        "depth contains infinite or negative": broken(frames, "cam0", depth=np.full((96, 96), -1.0, np.float32)),
        "depth has shape": broken(frames, "cam1", depth=np.zeros((96, 96, 3), np.float32)),
    }
    for expected, bad in cases.items():
        with pytest.raises(PerceptionInputError, match=expected.replace("(", r"\(").replace(")", r"\)")) as error:
            perception.process(bad)
        if bad.frames:
            assert "camera 'cam" in str(error.value)
    assert model.encode_calls == 0
    assert len(perception.process(frames).objects) == 3


def test_a_single_view_checkpoint_refuses_a_multi_camera_rig(scene):
    model, cameras = scene
    single_view = PRESETS["clevr567"]
    assert single_view.model.lifting.view_aggregation == "single"
    with pytest.raises(PerceptionInputError, match="at most 1 source view"):
        Perception(model, single_view, PerceptionConfig(), SCENE_BOX).process(frame_set(SEPARATED, cameras)[0])


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="opacity_threshold"):
        PerceptionConfig(opacity_threshold=1.5)
    with pytest.raises(ValueError, match="render_size"):
        PerceptionConfig(render_size=(0, 64))
    with pytest.raises(ValueError, match="precision must be one of"):
        PerceptionConfig(precision="half")


def test_slots_with_too_few_pixels_are_not_published(scene):
    model, cameras = scene
    frames, _ = frame_set(SEPARATED, cameras)
    result = Perception(model, PRESET, PerceptionConfig(min_pixels=10_000), SCENE_BOX).process(frames)
    assert result.objects == () and all(np.all(labels == 0) for labels in result.labels.values())


class _RayCounter:
    """Passes render_rays through to the known field, counting the rays it is asked for."""

    def __init__(self, model) -> None:
        self.model, self.rays = model, 0

    def render_rays(self, encoding, rays, **kwargs):
        self.rays += rays.num_rays
        return self.model.render_rays(encoding, rays, **kwargs)


def _one_and_two_pass(scene, sampling: SurfaceSampling):
    """One-pass and surface-guided renders of the known field at 64x64, and the fine pass's ray count."""
    model, cameras = scene
    render_cameras = [c.resized(64, 64) for c in cameras]
    interval = RayInterval(PRESET.data.near, PRESET.data.far, 1.1)
    encoding = model.encode_scene(None)
    one_pass = render_views(model, encoding, render_cameras, SCENE_BOX, interval, 4096)
    fine = _RayCounter(model)
    two_pass = render_views_surface_guided(model, fine, encoding, render_cameras, SCENE_BOX, interval, 4096, sampling)
    return one_pass, two_pass, fine.rays


def test_surface_guided_sampling_still_lands_on_the_surfaces(scene):
    """The fine pass only samples near the coarse pass's surfaces; the known field has sharp ones."""
    one_pass, two_pass, _ = _one_and_two_pass(scene, SurfaceSampling(8, window=0.1))
    for single, guided in zip(one_pass, two_pass):
        agree = single.slot_probs.argmax(-1) == guided.slot_probs.argmax(-1)
        assert agree.mean() > 0.99
        both = np.isfinite(single.distance) & np.isfinite(guided.distance)
        assert np.abs(single.distance[both] - guided.distance[both]).max() < 1e-4


def test_background_skip_renders_only_near_objects_and_keeps_the_labels(scene):
    """Pixels whose coarse neighbourhood is surely table keep the coarse values; the rest match one pass."""
    _, _, all_rays = _one_and_two_pass(scene, SurfaceSampling(8, window=0.1))
    one_pass, skipping, skipped_rays = _one_and_two_pass(scene, SurfaceSampling(8, window=0.1, background_skip=0.9))
    assert skipped_rays < 0.5 * all_rays
    for single, skipped in zip(one_pass, skipping):
        assert (single.slot_probs.argmax(-1) == skipped.slot_probs.argmax(-1)).mean() > 0.98
        objects = single.slot_probs.argmax(-1) > 0
        assert (skipped.slot_probs.argmax(-1)[objects] > 0).mean() > 0.95


def test_whole_ray_background_skip_renders_fewer_rays_and_matches_one_pass_where_it_renders(scene):
    """The default second pass: whole rays as in one pass, but none through surely-table pixels."""
    _, _, fine_rays = _one_and_two_pass(scene, SurfaceSampling(8, window=0.1))
    one_pass, skipping, skipped_rays = _one_and_two_pass(scene, SurfaceSampling(background_skip=0.9))
    assert skipped_rays < 0.5 * fine_rays
    for single, skipped in zip(one_pass, skipping):
        objects = single.slot_probs.argmax(-1) > 0
        assert np.array_equal(skipped.slot_probs[objects], single.slot_probs[objects])
        assert np.array_equal(skipped.distance[objects], single.distance[objects])
        assert (single.slot_probs.argmax(-1) == skipped.slot_probs.argmax(-1)).mean() > 0.98


def test_a_second_pass_that_saves_nothing_is_refused():
    with pytest.raises(ValueError, match="neither fine_points nor background_skip"):
        SurfaceSampling()


@pytest.mark.slow
@pytest.mark.parametrize("precision, dtype", [("float32", "torch.float32"), ("bfloat16", "torch.bfloat16")])
def test_the_precision_setting_reaches_the_decoder(precision, dtype):
    """Untrained tiny SlotLifter: the decoder's matrix products run in the configured dtype."""
    import torch

    from slotlifter_node.model.slotlifter import SlotLifter

    torch.manual_seed(0)
    model = SlotLifter(PRESET.model)
    seen = set()
    model.decoder.to_query.register_forward_hook(lambda module, args, output: seen.add(str(output.dtype)))
    config = PerceptionConfig(render_size=(8, 8), precision=precision, surface_sampling=SurfaceSampling(coarse_factor=2, background_skip=0.9))
    result = Perception(model, PRESET, config, SCENE_BOX).process(frame_set(SEPARATED, ring_cameras(32))[0])
    assert seen == {dtype}
    assert all(labels.shape == (32, 32) for labels in result.labels.values())


@pytest.mark.slow
def test_surface_guided_pipeline_runs_the_real_model_with_fewer_points_per_ray():
    """Untrained tiny SlotLifter: checks the wiring (shared weights, shapes), not the quality."""
    import torch

    from slotlifter_node.model.slotlifter import SlotLifter

    torch.manual_seed(0)
    model = SlotLifter(PRESET.model)
    config = PerceptionConfig(render_size=(8, 8), surface_sampling=SurfaceSampling(4, coarse_factor=2))
    perception = Perception(model, PRESET, config, SCENE_BOX)
    assert perception._fine_model.config.num_points == 4
    assert all(a.data_ptr() == b.data_ptr() for a, b in zip(model.parameters(), perception._fine_model.parameters()))
    result = perception.process(frame_set(SEPARATED, ring_cameras(32))[0])
    assert all(labels.shape == (32, 32) for labels in result.labels.values())


def test_distorted_cameras_are_undistorted_for_the_model_and_masks_follow_the_lens(scene):
    model, cameras = scene
    distorted = [Camera(c.name, c.width, c.height, c.K, c.cam_to_world, np.array([-0.25, 0.08, 0.001, -0.001, 0.0])) for c in cameras]
    frames, truth = frame_set(SEPARATED, distorted)
    result = Perception(model, PRESET, PerceptionConfig(), SCENE_BOX).process(frames)
    for index, obj in match_objects(result, truth).items():
        assert np.percentile(surface_error(obj.points, SEPARATED[index - 1]), 95) < 0.002
        for name, mask in obj.masks.items():
            expected = truth[name] == index
            assert (mask & expected).sum() / (mask | expected).sum() > 0.75


def test_frames_from_cameras_outside_the_rig_are_refused(scene):
    model, cameras = scene
    rig = load_rig(Path(__file__).resolve().parents[3] / "calibration" / "rigs" / "sim-tabletop-4cam.yaml")
    frames, _ = frame_set(SEPARATED, [Camera("side_cam", c.width, c.height, c.K, c.cam_to_world) for c in cameras[:1]])
    with pytest.raises(PerceptionInputError, match="'side_cam'.*not in rig"):
        Perception(model, PRESET, PerceptionConfig(), rig).process(frames)


@pytest.mark.parametrize("threshold", [0.5, 0.9])
def test_the_table_skip_renders_everywhere_an_object_seen_by_one_coarse_ray_may_reach(threshold):
    """One coarse ray (of 8x8) sees an object: every pixel short of its neighbours' rays is
    rendered (the object may reach that far unseen), no pixel beyond them but the image border
    (where the table's upsampled depth would be extrapolated)."""
    from slotlifter_node.perception.rendering import _settled_background

    coarse = np.zeros((8, 8, 3), np.float32)
    coarse[..., 0] = 1.0
    coarse[4, 4] = (0.0, 1.0, 0.0)
    settled = _settled_background(coarse, ring_cameras(32)[0], threshold).reshape(32, 32)
    # that ray passes through full-resolution pixel coordinate 17.5, its neighbours through 13.5 and 21.5
    expected = np.ones((32, 32), bool)
    expected[14:22, 14:22] = False
    expected[:3], expected[-3:], expected[:, :3], expected[:, -3:] = False, False, False, False  # the border always is
    assert np.array_equal(settled, expected)


def test_the_coarse_pass_never_spaces_its_rays_wider_than_16_across():
    from slotlifter_node.perception.rendering import _coarse_size

    sampling = SurfaceSampling(background_skip=0.5)
    assert [_coarse_size(size, sampling) for size in (128, 64, 32, 8)] == [32, 16, 16, 8]
    assert _coarse_size(32, SurfaceSampling(background_skip=0.5, min_coarse_size=4)) == 8


@pytest.mark.slow
def test_an_encoder_that_reads_depth_gets_each_cameras_measured_depth_in_model_units():
    from slotlifter_node.model.slotlifter import SlotLifter

    encoder = dataclasses.replace(PRESET.model.encoder, depth_input=True)
    preset = dataclasses.replace(PRESET, model=dataclasses.replace(PRESET.model, encoder=encoder))
    model = SlotLifter(preset.model).eval()
    seen = []
    model.encoder.register_forward_pre_hook(lambda module, args: seen.append(args[1]))
    frames, _ = frame_set(SEPARATED, ring_cameras(preset.data.image_size[0]))  # the model's own input size
    frames.frames["cam1"] = dataclasses.replace(frames.frames["cam1"], depth=None)
    Perception(model, preset, PerceptionConfig(render_size=(8, 8)), SCENE_BOX).process(frames)
    points, measured = seen[0][:, :3], seen[0][:, 3].bool()  # [V, 3, H, W], [V, H, W]
    assert not measured[1].any()  # cam1 sent no depth
    for view, name in ((0, "cam0"), (2, "cam2")):
        frame = frames.frames[name]
        expected = np.isfinite(frame.depth)
        assert np.array_equal(measured[view].numpy(), expected)
        # back in metres, each measured pixel's point lies at the frame's own depth along its camera's axis
        world = SCENE_BOX.points_to_world(points[view].permute(1, 2, 0)[measured[view]].double().numpy())
        _, z = frame.camera.project(world)
        np.testing.assert_allclose(z, frame.depth[expected], atol=1e-4)


@pytest.mark.slow
@pytest.mark.parametrize(("decoder_options", "gets_depth"), [({"free_space_margin": 0.1}, True), ({"occlusion_margin": 0.3}, True), ({}, False)])
def test_a_model_whose_decoder_tests_measured_depth_is_given_it(decoder_options, gets_depth):
    from slotlifter_node.model.slotlifter import SlotLifter

    decoder = dataclasses.replace(PRESET.model.decoder, **decoder_options)
    preset = dataclasses.replace(PRESET, model=dataclasses.replace(PRESET.model, decoder=decoder))
    model = SlotLifter(preset.model).eval()
    seen = []
    encode_scene = model.encode_scene
    model.encode_scene = lambda source, **kwargs: seen.append(source.depth) or encode_scene(source, **kwargs)
    frames, _ = frame_set(SEPARATED, ring_cameras(preset.data.image_size[0]))
    Perception(model, preset, PerceptionConfig(render_size=(8, 8)), SCENE_BOX).process(frames)
    assert (seen[0] is not None) == gets_depth
    if gets_depth:  # model units: the scene box maps the frames' metres
        expected = SCENE_BOX.distance_to_model(frames.frames["cam0"].depth)
        np.testing.assert_allclose(seen[0][0, 0].numpy(), expected, atol=1e-5, equal_nan=True)
