"""The stow domain with pybullet really running: reach from a moving base, blocked placements,
reasons, IK by forward kinematics, instances, the uniform sampler and a greedy solve."""

from __future__ import annotations

import numpy as np
import pybullet
import pytest

from gandi.learn.options import SIRSettings
from gandi.learn.ratio.resampling import ResamplingSampler, scored_view, staged_proposal
from gandi_tasks import pybullet_world as pw
from gandi_tasks import stow as st
from gandi_tasks.side_grasp import ANGLE_TOLERANCE, POSITION_TOLERANCE


@pytest.fixture(scope="module")
def domain() -> st.Stow:
    st.stow_world()  # build the world and its seed table once (~11 s)
    return st.Stow()


@pytest.fixture()
def empty() -> st.StowInstance:
    return st.StowInstance(seed=-1, obstacles=())


def action(x: float, y: float, base_x: float, base_y: float) -> np.ndarray:
    return np.array([x, y, base_x, base_y])


def test_placement_reachable_from_a_base_in_front_is_unreachable_from_a_far_base(domain, empty):
    assert domain.step(empty, (), action(0.0, 0.15, 0.0, -0.5)).feasible
    assert domain.step(empty, (), action(0.0, 0.15, 1.9, -1.4)).reason == "no_ik"
    assert domain.step(empty, (), action(0.5, 0.25, 0.5, -0.4)).feasible
    assert domain.step(empty, (), action(0.5, 0.25, -0.5, -0.4)).reason == "no_ik"


def test_outside_bin_is_rejected(domain, empty):
    for x, y in ([0.25, 0.15], [0.0, 0.29], [0.0, 0.01], [-0.68, 0.15], [0.19, 0.15]):
        assert domain.step(empty, (), action(x, y, x, -0.5)).reason == "outside_bin"


def test_overlap_with_an_obstacle_or_a_placed_object_is_rejected(domain):
    instance = st.StowInstance(-1, ((0.0, 0.15),))
    assert domain.step(instance, (), action(0.05, 0.18, 0.0, -0.5)).reason == "overlap"
    assert domain.step(instance, (), action(0.065, 0.18, 0.0, -0.5)).reason != "overlap"
    state = domain.step(instance, (), action(-0.5, 0.2, -0.5, -0.5)).state
    assert state is not None
    assert domain.step(instance, state, action(-0.45, 0.15, -0.5, -0.5)).reason == "overlap"


def test_approach_blocked_by_an_obstacle_in_front(domain):
    instance = st.StowInstance(-1, ((0.0, 0.05),))
    assert domain.step(instance, (), action(0.05, 0.22, 0.0, -0.5)).reason == "approach_blocked"
    assert domain.step(instance, (), action(0.0, 0.13, 0.0, -0.5)).reason == "approach_blocked"
    # the same placement with the obstacle moved to the next bin is fine
    elsewhere = st.StowInstance(-1, ((0.5, 0.05),))
    assert domain.step(elsewhere, (), action(0.05, 0.22, 0.0, -0.5)).feasible


def test_base_outside_its_region_is_rejected(domain, empty):
    for base in ([0.0, -0.2], [2.1, -0.5], [0.0, -1.6]):
        assert domain.step(empty, (), action(0.0, 0.15, *base)).reason == "base_outside"


def test_arm_collisions_with_a_wall_and_a_touching_neighbour(domain, empty):
    # next to the side wall in the back row the 0.2 m wide hand meets the wall
    assert domain.step(empty, (), action(0.15, 0.255, 0.15, -0.45)).reason == "arm_collision"
    state = domain.step(empty, (), action(0.0, 0.2, 0.0, -0.5)).state
    assert state is not None
    assert domain.step(empty, state, action(0.07, 0.2, 0.07, -0.5)).reason == "arm_collision"
    assert domain.step(empty, state, action(0.12, 0.2, 0.12, -0.5)).feasible


def test_accepted_ik_is_within_tolerance_by_forward_kinematics(domain):
    world = st.stow_world()
    world.pose_scene((), ())
    for x, y, base_x, base_y in ([0.0, 0.25, 0.0, -0.4], [-0.5, 0.1, -0.3, -0.6], [0.55, 0.05, 0.9, -0.5]):
        check = st.fast_arm_check(world, x, y, base_x, base_y)
        assert check.reason is None
        assert np.all(check.joints >= pw.PANDA_LOWER) and np.all(check.joints <= pw.PANDA_UPPER)
        world.set_base(base_x, base_y)
        pw.set_joint_positions(world.client, world.robot, pw.PANDA_ARM_JOINTS, check.joints)
        pos_err, ang_err = pw.link_pose_error(
            world.client, world.robot, pw.PANDA_GRASP_LINK, st.grasp_position(x, y), check.orientation
        )
        assert pos_err <= POSITION_TOLERANCE and ang_err <= ANGLE_TOLERANCE


def test_step_many_agrees_with_step(domain):
    instance = domain.instance(0)
    rng = np.random.default_rng(3)
    actions = domain.uniform_sampler().sample(domain.context(instance, ()), 10, rng)
    many = domain.step_many(instance, (), actions)
    assert [t.reason for t in many] == [domain.step(instance, (), a).reason for a in actions]


def test_instances_are_deterministic_with_obstacles_in_bins(domain):
    for seed in range(3):
        instance = domain.instance(seed)
        assert instance == domain.instance(seed)
        obstacles = np.array(instance.obstacles)
        assert obstacles.shape == (st.N_OBSTACLES, 2)
        assert [tuple(o) for o in obstacles] == sorted(map(tuple, obstacles))
        half = st.OBSTACLE_SIZE / 2
        in_a_bin = [
            any(abs(x - cx) <= st.BIN_HALF_WIDTH - half for cx in st.BIN_CENTRES_X) and half <= y <= st.BIN_DEPTH - half
            for x, y in obstacles
        ]
        assert all(in_a_bin)
        gaps = np.max(np.abs(obstacles[:, None] - obstacles[None]), axis=-1) + np.eye(len(obstacles))
        assert np.all(gaps >= st.OBSTACLE_SIZE - 1e-12)
        context = domain.context(instance, ())
        assert context.shape == domain.context_shape == (10, 2) and context.dtype == np.float32
        np.testing.assert_array_equal(domain.omega(instance), np.ravel(instance.obstacles))
        np.testing.assert_allclose(context.ravel(), domain.omega(instance), atol=1e-7)
        assert domain.instance_from_omega(seed, domain.omega(instance)) == instance  # exact: float64
    assert domain.instance(0) != domain.instance(1)
    with pytest.raises(ValueError, match="10 obstacle"):
        domain.instance_from_omega(0, np.zeros(8))


def test_uniform_sampler_bases_reach_more_often_than_uniform_bases(domain):
    instance = st.StowInstance(-1, ((-0.55, 0.25), (0.4, 0.2)))  # an almost empty scene
    rng = np.random.default_rng(0)
    sampler = domain.uniform_sampler()
    actions = sampler.sample(np.array(instance.obstacles), 40, rng)
    assert actions.shape == (40, 4)
    assert np.all(actions >= domain.action_low) and np.all(actions <= domain.action_high)
    blind = actions.copy()
    blind[:, 2:] = rng.uniform(st.BASE_LOW, st.BASE_HIGH, (40, 2))
    sampled_ok = sum(t.feasible for t in domain.step_many(instance, (), actions))
    blind_ok = sum(t.feasible for t in domain.step_many(instance, (), blind))
    assert sampled_ok == sampler.searched - sampler.exhausted  # nothing placed: the sampler's check is the domain's
    assert sampled_ok > max(2 * blind_ok, 5)
    assert 0 <= sampler.exhausted <= sampler.searched <= 40


def test_uniform_placements_never_fall_outside_a_bin_and_cover_the_bins_evenly():
    """10,000 draws of the paper's sampler all lie in a bin, each bin gets a third within a
    binomial bound, and both ends of each bin's usable area are reached; the bounding-box
    sampler (the old one) puts about 46% outside every bin."""
    xy = st.uniform_placements(np.random.default_rng(0), 10_000)
    bins = st.bin_of(xy)
    assert np.all(bins >= 0)
    counts = np.bincount(bins, minlength=3)
    assert np.all(np.abs(counts - 10_000 / 3) < 4 * np.sqrt(10_000 * (1 / 3) * (2 / 3)))  # 4 sigma
    half = st.OBJECT_SIZE / 2
    for b, cx in enumerate(st.BIN_CENTRES_X):
        inside = xy[bins == b]
        assert inside[:, 0].min() < cx - st.BIN_HALF_WIDTH + half + 0.005
        assert inside[:, 0].max() > cx + st.BIN_HALF_WIDTH - half - 0.005
        assert inside[:, 1].min() < half + 0.005 and inside[:, 1].max() > st.BIN_DEPTH - half - 0.005
    box = st.uniform_placements(np.random.default_rng(0), 10_000, "box")
    assert 0.43 < np.mean(st.bin_of(box) < 0) < 0.49
    with pytest.raises(ValueError, match="placement sampler"):
        st.uniform_placements(np.random.default_rng(0), 3, "shelf")


def test_the_domains_uniform_sampler_places_in_bins_unless_told_otherwise(domain):
    instance = st.StowInstance(-1, ((-0.55, 0.25), (0.4, 0.2)))
    actions = domain.uniform_sampler().sample(np.array(instance.obstacles), 60, np.random.default_rng(2))
    assert np.all(st.bin_of(actions[:, :2]) >= 0)
    box = (
        st.Stow(uniform_placements="box")
        .uniform_sampler()
        .sample(np.array(instance.obstacles), 60, np.random.default_rng(2))
    )
    assert np.any(st.bin_of(box[:, :2]) < 0)
    with pytest.raises(ValueError, match="^uniform_placements"):
        st.Stow(uniform_placements="shelf")


def test_uniform_sampler_counts_exhausted_searches(domain):
    """With three base tries per placement most searches find no reaching base: the sampler counts
    exactly the actions whose placement passes the placement checks (searched) and, of those,
    the ones the arm cannot do from the base it hands out (exhausted)."""
    instance = st.StowInstance(-1, ((-0.55, 0.25), (0.4, 0.2)))
    sampler = st.UniformStowSampler(tries=3)
    actions = sampler.sample(np.array(instance.obstacles), 30, np.random.default_rng(1))
    reasons = [t.reason for t in domain.step_many(instance, (), actions)]
    assert "base_outside" not in reasons
    assert sampler.searched == sum(r not in ("outside_bin", "overlap", "approach_blocked") for r in reasons)
    assert sampler.exhausted == sum(r in ("no_ik", "arm_collision") for r in reasons) > 0
    assert sampler.searched - sampler.exhausted == reasons.count(None) > 0


def test_sir_scores_placements_and_searches_bases_for_the_chosen_only(domain):
    """Staged, sir's ratio sees placements (2 columns) and only the k chosen pay a base search;
    unstaged, every one of the M x k candidates does. The scorer here wants the right bin."""
    obstacles = np.array(((-0.55, 0.25), (0.4, 0.2)))
    uniform = domain.uniform_sampler()
    assert staged_proposal(uniform, domain, SIRSettings()) is uniform
    assert scored_view(domain, SIRSettings()).width == 2 and scored_view(domain, SIRSettings(staged=False)).width == 4
    right_bin = lambda context, placements: (placements[:, 0] > 0.3).astype(float)  # noqa: E731
    staged = ResamplingSampler(uniform, right_bin, SIRSettings(candidates=8), staged=uniform)
    rng = np.random.default_rng(3)
    checks = domain.arm_checks()
    actions = np.concatenate([staged.sample(obstacles, 3, rng) for _ in range(10)])
    staged_checks, staged_searched = domain.arm_checks() - checks, uniform.searched
    assert actions.shape == (30, 4) and np.all(actions[:, 0] > 0.3)
    assert 0 < staged_searched <= 30
    assert sum(t.feasible for t in domain.step_many(st.StowInstance(-1, tuple(map(tuple, obstacles))), (), actions)) > 0
    full = st.UniformStowSampler()
    unstaged = ResamplingSampler(full, lambda context, a: right_bin(context, a[:, :2]), SIRSettings(candidates=8))
    checks = domain.arm_checks()
    assert np.all(np.concatenate([unstaged.sample(obstacles, 3, rng) for _ in range(10)])[:, 0] > 0.3)
    assert full.searched > 4 * staged_searched
    assert domain.arm_checks() - checks > 2 * staged_checks


def test_greedy_loop_through_step_many_solves_an_instance(domain):
    instance = domain.instance(1)
    state = domain.initial_state(instance)
    offsets = np.array(st.GREEDY_BASE_OFFSETS)
    for placement in st.greedy_candidates():
        if domain.is_goal(instance, state):
            break
        actions = np.hstack([np.tile(placement, (len(offsets), 1)), placement - offsets])
        feasible = [t.state for t in domain.step_many(instance, state, actions) if t.feasible]
        if feasible:
            assert domain.heuristic(instance, feasible[0]) == domain.heuristic(instance, state) - 1
            state = feasible[0]
    assert domain.is_goal(instance, state)
    assert domain.heuristic(instance, state) == 0
    with pytest.raises(ValueError, match="all 8 objects"):
        domain.step(instance, state, action(0.0, 0.15, 0.0, -0.5))


def connected_clients() -> int:
    """Physics clients open in this process (pybullet's ids run below 1024)."""
    return sum(pybullet.isConnected(physicsClientId=i) for i in range(1024))


def test_world_is_built_once_per_process_and_re_posed_between_checks(domain):
    world = st.stow_world()
    clients = connected_clients()
    # a second handle drives the same physics: a scene posed through one is hit through the other
    again = st.stow_world()
    world.pose_scene((), ((0.0, 0.2),))
    assert st.fast_arm_check(again, 0.07, 0.2, 0.07, -0.5).reason == "arm_collision"  # against the neighbour
    world.pose_scene((), ((-0.15, 0.2),))
    assert st.fast_arm_check(again, 0.07, 0.2, 0.07, -0.5).reason is None  # the neighbour moved away
    # re-posing leaves no trace: one scene's verdicts come back after a full scene, after more objects
    # (touching the placements that are feasible here) and after as many obstacles and objects elsewhere
    instance, state = st.StowInstance(-1, ((-0.5, 0.25), (0.45, 0.25))), ((0.0, 0.2), (0.5, 0.05))
    near = [
        action(0.07, 0.2, 0.07, -0.5),
        action(0.12, 0.2, 0.12, -0.5),
        action(-0.1, 0.15, -0.1, -0.5),
        action(-0.5, 0.1, -0.5, -0.5),
    ]
    actions = np.vstack(
        [domain.uniform_sampler().sample(np.array(instance.obstacles), 16, np.random.default_rng(2)), near]
    )
    verdicts = [t.reason for t in domain.step_many(instance, state, actions)]
    assert verdicts[-4:] == ["arm_collision", None, None, None]
    full = (
        tuple((x, 0.1) for x in (-0.65, -0.55, -0.45, -0.35, -0.1, 0.0, 0.1, 0.35, 0.5, 0.65)),
        tuple((float(x), 0.25) for x in np.linspace(-0.6, 0.6, st.N_OBJECTS)),
    )
    touching = (instance.obstacles, (*state, (0.19, 0.2), (-0.17, 0.15), (-0.43, 0.1)))
    elsewhere = (((0.0, 0.05), (-0.5, 0.15)), ((-0.45, 0.2), (0.0, 0.25)))
    for obstacles, scene in (full, touching, elsewhere):
        world.pose_scene(obstacles, scene)
        assert [t.reason for t in domain.step_many(instance, state, actions)] == verdicts
    assert [t.reason for t in domain.step_many(instance, touching[1], actions[-3:])] == ["arm_collision"] * 3
    assert connected_clients() == clients  # all of that in the one world: no new physics client


def test_complete_finishes_a_partial_stow_and_every_step_is_feasible(domain):
    instance = domain.instance(1_000_000)
    first = st.greedy_stow(instance.obstacles)
    assert first is not None
    partial = first[:3]
    full = domain.complete(instance, partial)
    assert full is not None and full[:3] == partial and domain.is_goal(instance, full)
    state = partial
    for placement in full[3:]:  # replay: each added object really is a feasible action from the state before
        actions = np.hstack(
            [
                np.repeat(np.array(placement)[None], len(st.GREEDY_BASE_OFFSETS), 0),
                np.array(placement) - np.array(st.GREEDY_BASE_OFFSETS),
            ]
        )
        assert any(t.feasible and t.state[-1] == placement for t in domain.step_many(instance, state, actions))
        state = state + (placement,)


def test_a_lighter_crowding_builds_its_own_bodies_instances_and_contexts(domain):
    """Fewer, larger obstacles and fewer, smaller objects: the world's bodies follow the crowding
    (a 0.05 m object fits where a 0.07 m one would overlap), instances and contexts have its
    counts, and the paper's crowding comes back unchanged afterwards."""
    light = st.Crowding(n_obstacles=4, obstacle_size=0.06, n_objects=5, object_size=0.05)
    small = st.Stow(context="state", crowding=light)
    instance = small.instance(3)
    assert len(instance.obstacles) == 4 and small.context_shape == (9, 3)
    assert small.context(instance, ()).shape == (9, 3)
    assert st.context_obstacles(small.context(instance, ())).shape == (4, 2)
    assert st.Stow(crowding=light).context(instance, ()).shape == (4, 2)
    plan = small.complete(instance, ())
    assert plan is not None and len(plan) == 5 and small.is_goal(instance, plan)
    obstacle = st.StowInstance(-1, ((0.0, 0.2),))
    beside = action(0.0, 0.2 - (0.06 + 0.05) / 2 - 0.002, 0.0, -0.5)  # clear of a 0.06 m obstacle by 2 mm
    assert small.step(obstacle, (), beside).reason != "overlap"
    assert domain.step(obstacle, (), beside).reason == "overlap"  # the paper's 0.07 m object on a 0.05 m obstacle
    world = st.stow_world(light)
    assert len(world.obstacle_bodies) == 4 and len(world.object_bodies) == 5
    assert domain.step(st.StowInstance(-1, ()), (), action(0.0, 0.15, 0.0, -0.5)).feasible
    assert len(st.stow_world().object_bodies) == st.N_OBJECTS


@pytest.mark.parametrize(
    "override, key",
    [
        ("domain.n_objects=0", "domain.n_objects"),
        ("domain.object_size=0.1", "domain.object_size"),
        ("domain.n_obstacles=-1", "domain.n_obstacles"),
        ("domain.uniform_placements=shelf", "domain.uniform_placements"),
    ],
)
def test_bad_crowding_keys_are_named(compose_cfg, override, key):
    from hydra.errors import ConfigCompositionException

    from gandi.core.errors import ConfigError
    from gandi.plan.domains import make_planning_domain

    with pytest.raises(ConfigError, match=f"^{key}"):
        make_planning_domain(compose_cfg("domain=stow", override).domain)
    with pytest.raises(ConfigCompositionException, match=r"domain\.n_obstacles=2\.5"):  # the schema's type
        compose_cfg("domain=stow", "domain.n_obstacles=2.5")


def test_the_context_shape_follows_the_crowding_in_the_config(compose_cfg):
    from gandi.plan.domains import make_planning_domain

    for overrides, shape in (
        (("domain.context=omega",), (10, 2)),
        (("domain.context=state",), (18, 3)),
        (("domain.context=state", "domain.n_obstacles=6", "domain.n_objects=5"), (11, 3)),
        (("domain.n_obstacles=6",), (6, 2)),
    ):
        cfg = compose_cfg("domain=stow", *overrides)
        assert tuple(cfg.domain.context_shape) == shape
        assert make_planning_domain(cfg.domain).context_shape == shape


def test_a_learned_base_proposal_reaches_more_placements_in_fewer_tries_and_a_flat_one_does_not(domain):
    """The base tries of 200 placements' searches (10 tries at most, each a real IK and collision
    check), kept by a recording sampler, train a reach classifier. Ranking uniform bases by it
    must reach at least 0.12 more of 80 new placements within the same 10 tries, in at most
    three quarters of the uniform search's tries (measured: 0.63 against 0.43, 4.4 against 7.8
    tries); a flat model (its last layer zeroed: the drawn order) must not (0.47, 7.1 tries)."""
    import torch

    from gandi.learn.classifiers.base_reach import base_ranking
    from gandi.learn.classifiers.feasibility import FeasibilityScorer, fit_feasibility
    from gandi.learn.options import ArchSettings, FeasibilitySettings
    from gandi.plan.data import ActionScaler, ContextScaler, LabelledDraws

    obstacles = np.array(((-0.55, 0.25), (0.4, 0.2)))
    recorder = st.UniformStowSampler(tries=10, recording=True)
    recorder.sample(obstacles, 200, np.random.default_rng(0))
    tries = recorder.take_tries()
    assert len(tries) >= recorder.searched and recorder.take_tries().shape == (0, 5)
    assert int(tries[:, 4].sum()) == recorder.searched - recorder.exhausted  # one reaching base per success
    contexts = np.repeat(obstacles.reshape(1, -1), len(tries), axis=0)
    draws = LabelledDraws(tries[:, :4], contexts, tries[:, 4] > 0.5, np.arange(len(tries)) % 10)
    box, context_scaler = ActionScaler(domain.action_low, domain.action_high), ContextScaler.fit(contexts)
    spec = ArchSettings("dense", 4, (16,), (16,), (32, 32)).ratio(4, (4,))
    module, _ = fit_feasibility(spec, draws, box, context_scaler, FeasibilitySettings(max_epochs=150, patience=20), 0)
    learned = FeasibilityScorer(module, box, context_scaler)
    flat_module, _ = fit_feasibility(spec, draws, box, context_scaler, FeasibilitySettings(max_epochs=1), 0)
    with torch.no_grad():
        flat_module.net.head[-1].weight.zero_()
    orders = {
        "uniform": None,
        "learned": base_ranking(learned),
        "flat": base_ranking(FeasibilityScorer(flat_module, box, context_scaler)),
    }
    tries_per_placement, reached = {}, {}
    for name, order in orders.items():
        sampler = st.UniformStowSampler(tries=10, base_order=order, recording=True)
        sampler.sample(obstacles, 80, np.random.default_rng(2))
        tries_per_placement[name] = len(sampler.take_tries()) / sampler.searched
        reached[name] = 1 - sampler.exhausted / sampler.searched
    assert reached["learned"] >= reached["uniform"] + 0.12, (reached, tries_per_placement)
    assert tries_per_placement["learned"] <= 0.75 * tries_per_placement["uniform"], tries_per_placement
    assert reached["flat"] <= reached["uniform"] + 0.1, reached
    assert tries_per_placement["flat"] >= 0.8 * tries_per_placement["uniform"], tries_per_placement

    # learned_same_checks: the bases the seed table admits, ranked, as many as the table admits
    # of the uniform search's own tries (the first ``tries`` candidates)
    within = st.UniformStowSampler(tries=10, base_order=orders["learned"], same_checks=True)
    world = st.stow_world()
    world.pose_scene(tuple(map(tuple, obstacles)), ())
    budgets = []
    for seed in range(40):
        x, y = st.uniform_placements(np.random.default_rng(seed), 1, "bins")[0]
        bases = within._ranked_bases(world, obstacles, x, y, np.random.default_rng(seed))
        candidates = np.random.default_rng(seed).uniform(st.BASE_LOW, st.BASE_HIGH, (10 * st.BASE_CANDIDATES, 2))
        admits = [bool(st.table_seeds(world, x - bx, y - by)) for bx, by in candidates]
        budgets.append(budget := sum(admits[:10]))
        if budget == 0:
            np.testing.assert_array_equal(bases, candidates[9:10])  # fails free, as the uniform search would
            continue
        assert len(bases) == budget and all(st.table_seeds(world, x - bx, y - by) for bx, by in bases)
        p = learned.many(obstacles.reshape(1, -1), np.hstack([np.tile((x, y), (budget, 1)), bases])[None])[0]
        assert np.all(np.diff(p) <= 1e-6), p  # the most promising first
    assert 0 < sum(b == 0 for b in budgets) < len(budgets) and max(budgets) >= 2, budgets
