"""Rendering: frames through highway-env's graphics, overlays, caption, camera, replay frames, and
the atomic video writer."""

import numpy as np
import pytest

from goop_env.env import GoopEnv
from goop_env.rendering import AMBULANCE_COLOR, Renderer, _dashes, agent_colors, violated_levels
from goop_env.rollout import rollout
from goop.video import VideoWriter, record_frames, write_video


def _count_color(frame: np.ndarray, color) -> int:
    return int(np.all(frame == np.array(color, dtype=np.uint8), axis=-1).sum())


@pytest.fixture
def env():
    e = GoopEnv("highway", render_mode="rgb_array")
    e.reset(seed=0)
    yield e
    e.close()


def test_rgb_array_frame_is_uint8_and_not_blank(env):
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.shape[0] % 2 == 0 and frame.shape[1] % 2 == 0  # fits H.264 without resizing
    colors = np.unique(frame.reshape(-1, 3), axis=0)
    assert len(colors) > 50  # road, markings, vehicles, anti-aliased labels and caption text
    assert frame.std() > 20  # not a flat (e.g. black) image
    assert _count_color(frame, AMBULANCE_COLOR) > 50  # the ambulance is on screen, in its colour


def test_traffic_frame_shows_every_car_in_its_own_colour():
    from goop_env.scenarios import get_scenario

    env = GoopEnv(get_scenario("highway-traffic").with_traffic(n_cars=8), render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    colors = agent_colors(env.scenario)
    assert len(set(colors.values())) == len(env.possible_agents) == 9
    assert all(_count_color(frame, c) > 20 for c in colors.values())  # at least its caption swatch
    env.close()


def test_renderer_is_cached_on_the_env(env):
    env.render()
    renderer = env._renderer
    env.step({a: np.zeros(2) for a in env.agents})
    env.render()
    assert env._renderer is renderer


def test_overlays_change_the_frame(env):
    plain = env.render()
    env.set_overlays(plans={"ambulance": [[0.0, 0.0], [10.0, 1.0], [20.0, 3.0]]},
                     predictions={"car_1": [[90.0, 4.0], [70.0, 4.0], [50.0, 3.0]]})
    drawn = env.render()
    assert drawn.shape == plain.shape
    changed = np.any(drawn != plain, axis=-1)
    assert changed.sum() > 100
    # the solid plan is drawn in the ambulance's colour where there was none before
    assert _count_color(drawn, AMBULANCE_COLOR) > _count_color(plain, AMBULANCE_COLOR)


def test_caption_shows_violations(env):
    renderer = Renderer(env)
    x = env.joint_state()
    ok = renderer.draw(x, t=3, violations={a: [0.0] * 3 for a in env.agents})
    bad = renderer.draw(x, t=3, violations={a: [1.0] * 3 for a in env.agents})
    world = renderer.world_height
    assert np.array_equal(ok[:world], bad[:world])  # same scene
    assert not np.array_equal(ok[world:], bad[world:])  # different caption
    assert violated_levels([0.0, 2.0, 1e-9, 0.5]) == [1, 3]


def test_camera_follows_the_ambulance(env):
    renderer = Renderer(env)
    x = env.joint_state()
    far = x.copy()
    far[:, 0] += 150.0  # every vehicle 150 m further: still in the frame
    for states in (x, far):
        frame = renderer.draw(states, t=1)
        assert _count_color(frame[: renderer.world_height], AMBULANCE_COLOR) > 50


def test_record_frames_equal_the_live_frames():
    from agents.base import make_policies, parse_assignments

    env = GoopEnv("highway", render_mode="rgb_array", max_cycles=6)
    policies = make_policies(env, parse_assignments("all=scripted:yield", env.possible_agents))
    live = []
    record = rollout(env, policies, seed=1, on_step=lambda e, t: live.append(e.render()))
    replayed = list(record_frames(record))
    assert len(live) == len(replayed) == record.steps + 1 == 7
    for a, b in zip(live, replayed):
        assert np.array_equal(a, b)


def test_dashes_split_a_polyline():
    dashes = _dashes(np.array([[0.0, 0.0], [100.0, 0.0]]), dash=8.0, gap=6.0)
    assert len(dashes) == 8  # starts at 0, 14, ..., 98
    assert all(abs((b[0] - a[0]) - 8.0) < 1e-9 for a, b in dashes[:-1])


def test_video_writer_leaves_nothing_on_failure(tmp_path):
    frame = np.zeros((10, 12, 3), dtype=np.uint8)
    with pytest.raises(RuntimeError, match="boom"):
        with VideoWriter(tmp_path / "v.mp4", fps=10) as writer:
            writer.append(frame)
            raise RuntimeError("boom")
    with pytest.raises(ValueError, match="shape"):
        write_video(tmp_path / "w.mp4", [frame, np.zeros((12, 12, 3), np.uint8)], fps=10)
    with pytest.raises(ValueError, match="no frames"):
        write_video(tmp_path / "e.gif", [], fps=10)
    with pytest.raises(ValueError, match=r"'\.avi'.*\['\.mp4', '\.gif'\]"):
        write_video(tmp_path / "v.avi", [frame], fps=10)
    assert list(tmp_path.iterdir()) == []


def test_odd_frames_are_padded_for_h264(tmp_path):
    import imageio.v2 as imageio

    frames = [np.full((11, 13, 3), 40 * k, dtype=np.uint8) for k in range(4)]
    assert write_video(tmp_path / "odd.mp4", frames, fps=5) == 4
    reader = imageio.get_reader(tmp_path / "odd.mp4")
    assert reader.get_meta_data()["size"] == (14, 12)
    assert reader.count_frames() == 4
    reader.close()


def test_trajectory_figure_draws_paths_predictions_and_preferences(tmp_path):
    from agents.base import make_policies, parse_assignments
    from goop.figures import save_trajectory_figure, trajectory_figure

    env = GoopEnv("city", max_cycles=10)
    policies = make_policies(env, parse_assignments("all=scripted:lane", env.possible_agents))
    record = rollout(env, policies, seed=0)

    def dashed_lines(fig):
        road = fig.axes[0]
        return [ln for ln in road.get_lines()  # the white dashed lines are lane markings
                if ln.get_linestyle() == "--" and len(ln.get_xdata()) > 1 and ln.get_color() != "white"]

    plain = trajectory_figure(record)
    assert dashed_lines(plain) == []
    legend = " ".join(t.get_text() for t in plain.axes[0].get_legend().get_texts())
    assert "stay_on_road > reach_goal" in legend and "stay_in_lane > not_brake > reach_goal" in legend
    assert len(plain.axes) == 4  # road, speed, lateral offset, pairwise distance
    distance_axis = plain.axes[3]
    radius = env.scenario.collision_radius
    assert any(list(ln.get_ydata()) == [radius, radius] for ln in distance_axis.get_lines())  # collision radius

    for k, overlay in enumerate(record.overlays):  # a prediction per 5-step stage
        stage = record.states[k - k % 5]
        overlay["predictions"] = {a: [stage[i][:2], [stage[i][0] + 10.0, stage[i][1]]] for i, a in enumerate(record.agents)}
    assert len(dashed_lines(trajectory_figure(record))) == 2 * len(record.agents)  # 2 stages x 3 agents
    save_trajectory_figure(record, tmp_path / "fig.png")
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]
    with pytest.raises(ValueError, match=r"'\.jpg'.*'\.png'"):
        save_trajectory_figure(record, tmp_path / "fig.jpg")


def test_city_pedestrian_pavements_are_part_of_the_scenario_and_drawn():
    """The city's pedestrians: no verge (the kerb at the road edge is the hard limit) and a
    pavement beyond it, kept by the scenario file, drawn in the video (its colour beyond both
    limits) and in the figure (a hatched band and its legend entry); a bad width is a ValueError
    naming the field."""
    from goop.figures import trajectory_figure
    from goop_env.rendering import PAVEMENT_COLOR
    from goop_env.road import RoadSpec
    from goop_env.scenarios import get_scenario, scenario_from_dict

    city, highway = get_scenario("city"), get_scenario("highway")
    assert city.road.verge == 0.0 and city.road.pavement > 0 and highway.road.pavement == 0.0
    assert scenario_from_dict(city.to_dict()).road == city.road and "pavement" not in highway.to_dict()["road"]
    with pytest.raises(ValueError, match="'pavement'.*-1"):
        RoadSpec(pavement=-1.0)
    env = GoopEnv("city", render_mode="rgb_array", max_cycles=2)
    env.reset(seed=0)
    frame = env.render()
    assert np.all(frame == PAVEMENT_COLOR, axis=-1).any()
    plain = GoopEnv("highway", render_mode="rgb_array", max_cycles=2)
    plain.reset(seed=0)
    assert not np.all(plain.render() == PAVEMENT_COLOR, axis=-1).any()
    from agents.base import make_policies

    short = GoopEnv("city", max_cycles=3)
    record = rollout(short, make_policies(short, {a: "scripted:lane" for a in city.agents}), seed=0)
    legend = " ".join(t.get_text() for t in trajectory_figure(record).axes[0].get_legend().get_texts())
    assert "pavement (pedestrians)" in legend
