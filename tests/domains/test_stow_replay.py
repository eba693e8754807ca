"""Uniform stow searches replayed against a recording: the speed-ups of the arm check
(tasks/side_grasp.py, tasks/pybullet_world.py, tasks/stow.py, tasks/grasp_pretest.py) leave every
search as it was.

The fixture (fixtures/stow_replay.json) holds 20 uniform searches on instances 9,000,000 on,
recorded with the code of commit 71cb378, before those speed-ups, under the planner and budget
conf/ composes for ``domain=stow`` (dfs, k = 3, 1800 sampled actions), the planner rng
``default_rng([0, seed])``. Per search it keeps the instance's obstacles, the totals (success,
sampled actions, arm checks, expansions, nodes, refusals by reason, the uniform sampler's base
searches), every draw's outcome in order, and hashes of the draws and of their arm checks.

Everything is compared exactly, and that rests on no machine's rounding. The obstacles and
draws come from the rng by single IEEE operations (the same bits on every x86-64), and the
draws are hashed at 1e-9 m anyway. An outcome is decided by comparisons against tolerances, of
numbers that do go through machine-dependent rounding (libm, BLAS kernels, numpy's SIMD
loops): such a comparison flips between machines only for a number within a few roundings
(1e-16) of its tolerance, and in these searches the nearest lie far off: an IK position error
1.0e-5 m from its 3 mm, an angle error 0.055 rad from its 0.1, two solutions' largest joint
difference 1.3e-6 rad from SAME_SOLUTION (of 29,077 acceptance tests and 2.2 million pairs).
The fast acceptance test (``pybullet_world.pose_accepted``) hands any error within 1e-9 of its
tolerance back to the exact test, so it decides as the old code on any machine.

    python tests/domains/test_stow_replay.py --record   # re-record (from a worktree of the old code)
"""

from __future__ import annotations

import argparse
import collections
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gandi.plan.samplers import domain_uniform_sampler
from gandi.plan.search import Budget, PlannerSettings, SearchResult
from gandi_tasks import grasp_pretest, side_grasp
from gandi_tasks import pybullet_world as pw
from gandi_tasks import stow as st
from gandi_tasks.quiet_pybullet import pybullet

FIXTURE = Path(__file__).parent / "fixtures" / "stow_replay.json"
SEED_START = 9_000_000
N_SEARCHES = 20
RUN_SEED = 0
# a draw's outcome as one character (FEASIBLE is "")
OUTCOME_CODES = {
    "": ".",
    "outside_bin": "b",
    "overlap": "o",
    "approach_blocked": "a",
    "base_outside": "B",
    "no_ik": "n",
    "arm_collision": "c",
}


def digest(*arrays: np.ndarray) -> str:
    """A short hash of the arrays' int64 values."""
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.int64).tobytes())
        h.update(b"|")
    return h.hexdigest()[:16]


def table_fingerprint(table: side_grasp.SeedTable) -> str:
    """A hash of the seed table at 1e-9 rad (a diagnosis: the searches rest on it)."""
    cells = np.array(sorted(table), dtype=np.int64).reshape(-1, 2)
    seeds = [s for cell in sorted(table) for s in table[cell]]
    joints = np.round(np.array([q for q, _ in seeds]).reshape(-1, 7) * 1e9)
    return digest(cells, np.array([len(table[c]) for c in sorted(table)]), joints, [b for _, b in seeds])


def summary(instance: st.StowInstance, result: SearchResult, searched: int, exhausted: int) -> dict[str, Any]:
    """What the fixture keeps of one search (see the module docstring)."""
    draws = result.draws
    assert draws is not None
    stats = result.stats
    actions = np.concatenate(draws.actions) if draws.actions else np.zeros((0, 4))
    own_checks = [c for per in draws.action_checks for c in per]
    return {
        "seed": instance.seed,
        "obstacles": [list(xy) for xy in instance.obstacles],
        "success": result.success,
        "stop": stats.stop,
        "sampled_actions": stats.sampled_actions,
        "checks": stats.checks,
        "expansions": stats.expansions,
        "nodes": len(result.nodes),
        "infeasible": dict(sorted(stats.infeasible.items())),
        "base_searches": searched,
        "exhausted_base_searches": exhausted,
        "outcomes": "".join(OUTCOME_CODES.get(o, "?") for per in draws.outcomes for o in per),
        "draws_hash": digest(np.round(actions * 1e9)),
        "checks_hash": digest(draws.checks, own_checks),
    }


def planner_settings(entry: dict[str, Any]) -> PlannerSettings:
    return PlannerSettings(
        entry["policy"], entry["k"], entry["reconsider"], entry["reconsider_penalty"], Budget(**entry["budget"])
    )


def run_searches(planner: PlannerSettings, domain: st.Stow, instances: list[st.StowInstance]) -> list[dict[str, Any]]:
    """The uniform searches on ``instances``, each summarised."""
    sampler = domain_uniform_sampler(domain)
    assert isinstance(sampler, st.UniformStowSampler)
    out = []
    for instance in instances:
        searched, exhausted = sampler.searched, sampler.exhausted
        rng = np.random.default_rng([RUN_SEED, instance.seed])
        result = planner.plan(domain, instance, sampler, rng, record_draws=True)
        out.append(summary(instance, result, sampler.searched - searched, sampler.exhausted - exhausted))
    return out


def first_difference(recorded: str, replayed: str) -> str:
    i = next((i for i, (a, b) in enumerate(zip(recorded, replayed)) if a != b), min(len(recorded), len(replayed)))
    return f"first differing draw {i}: recorded {recorded[i : i + 20]!r}, replayed {replayed[i : i + 20]!r}"


def test_uniform_stow_searches_replay_exactly():
    fixture = json.loads(FIXTURE.read_text())
    domain = st.Stow(**fixture["domain"])
    world = st.stow_world(domain.crowding)
    table_note = (
        "the seed table is the recorded one"
        if table_fingerprint(world.seed_table) == fixture["seed_table"]
        else "the seed table differs from the recorded one"
    )
    recorded = fixture["searches"]
    instances = [domain.instance(s["seed"]) for s in recorded]
    replayed = run_searches(planner_settings(fixture["planner"]), domain, instances)
    for old, new in zip(recorded, replayed, strict=True):
        where = f"instance {old['seed']} ({table_note})"
        assert new["obstacles"] == old["obstacles"], f"{where}: the instance changed"
        assert new["outcomes"] == old["outcomes"], f"{where}: {first_difference(old['outcomes'], new['outcomes'])}"
        assert new == old, f"{where}: " + ", ".join(k for k in old if new[k] != old[k])


def test_a_broken_shortcut_does_not_replay():
    """The replay can fail: with the collision queries' AABB pruning made unsound (bodies 2 cm
    into a link's box taken for apart), the first recorded search (instance 9,000,000) draws
    other outcomes."""
    fixture = json.loads(FIXTURE.read_text())
    domain = st.Stow(**fixture["domain"])
    old = fixture["searches"][0]
    instance = domain.instance(old["seed"])
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(pw, "CONTACT_SLACK", -0.02)
        new = run_searches(planner_settings(fixture["planner"]), domain, [instance])[0]
    assert new["obstacles"] == old["obstacles"]
    assert new["outcomes"] != old["outcomes"] and new["checks"] != old["checks"]


# ---------------------------------------------------------------- each shortcut against what it replaces


@pytest.fixture(scope="module")
def world() -> st.StowWorld:
    return st.stow_world()


def grasp_candidates(world: st.StowWorld, n: int, rng: np.random.Generator) -> list[tuple[float, float, float, float]]:
    """(placement x, y, base x, y) of uniform placements and bases the seed table admits."""
    found: list[tuple[float, float, float, float]] = []
    while len(found) < n:
        (x, y), (bx, by) = st.uniform_placements(rng, 1)[0], rng.uniform(st.BASE_LOW, st.BASE_HIGH)
        if st.table_seeds(world, x - bx, y - by):
            found.append((float(x), float(y), float(bx), float(by)))
    return found


def test_arm_contacts_answer_as_the_per_body_and_self_collision_queries(world):
    """Along the analytic solutions of many grasps, colliding and free, in a scene with obstacles
    and placed objects: ``ArmContacts.touches`` (recent contacts first, AABB-pruned link queries)
    says what ``pairwise_collision`` on every body and ``self_collision`` say."""
    instance = st.Stow().instance(9_000_001)
    world.pose_scene(instance.obstacles, ((0.0, 0.1), (0.45, 0.2), (-0.55, 0.05)))
    bodies, (client, robot) = world.scene_bodies, (world.client, world.robot)
    verdicts = []
    for x, y, bx, by in grasp_candidates(world, 120, np.random.default_rng(4)):
        world.set_base(bx, by)
        for _ in side_grasp.analytic_solutions(
            client, robot, side_grasp.grasp_position(x, y), st.table_seeds(world, x - bx, y - by)
        ):
            plain = any(pw.pairwise_collision(client, robot, b) for b in bodies) or pw.self_collision(client, robot)
            assert world.contacts.touches(bodies) == plain
            verdicts.append(plain)
    assert 50 < sum(verdicts) < len(verdicts) - 20  # both kinds were asked


def test_seeded_offsets_admit_the_offsets_with_table_seeds(world):
    rng = np.random.default_rng(5)
    offsets = rng.uniform((-3.0, -0.5), (3.0, 2.0), (4000, 2))
    admitted = world.seeded_offsets().admits(offsets[:, 0], offsets[:, 1])
    assert admitted.tolist() == [bool(st.table_seeds(world, dx, dy)) for dx, dy in offsets.tolist()]
    assert 200 < admitted.sum() < 3800


def test_peeked_draws_are_the_draws_one_at_a_time():
    one, many = np.random.default_rng(6), np.random.default_rng(6)
    singles = np.array([one.uniform(st.BASE_LOW, st.BASE_HIGH) for _ in range(7)])
    peeked = st.peek_uniform(many, st.BASE_LOW, st.BASE_HIGH, 50)
    np.testing.assert_array_equal(peeked[:7], singles)  # bit for bit
    many.uniform(st.BASE_LOW, st.BASE_HIGH, (7, 2))  # what a base search draws after peeking, having used 7
    assert many.random() == one.random()


def test_free_placements_are_those_numpy_rejection_lets_through():
    rng = np.random.default_rng(7)
    obstacles = np.array(st.Stow().instance(9_000_002).obstacles)
    xy = np.vstack([st.uniform_placements(rng, 300), rng.uniform(st.REGION_LOW, st.REGION_HIGH, (300, 2))])
    inside = np.tile((st.BASE_LOW + st.BASE_HIGH) / 2, (len(xy), 1))
    reasons = st.numpy_rejection(np.hstack([xy, inside]), obstacles, np.zeros((0, 2)))
    assert st.placements_free(xy, obstacles).tolist() == [r is None for r in reasons]


def test_the_plain_float_acceptance_decides_as_accept_joints(world):
    """Random arm configurations against targets at the grasp link's pose moved by up to twice
    the tolerances (so that decisions go both ways, many near the edges)."""
    client, robot = world.client, world.robot
    rng = np.random.default_rng(8)
    decisions = []
    for q in rng.uniform(pw.PANDA_LOWER, pw.PANDA_UPPER, (600, 7)):
        pw.pose_arm(client, robot, q)
        position, quaternion = pw.get_link_pose(client, robot, pw.PANDA_GRASP_LINK)
        target = position + rng.normal(size=3) * rng.uniform(0, 2 * side_grasp.POSITION_TOLERANCE) / np.sqrt(3)
        turn = pybullet.getQuaternionFromAxisAngle(rng.normal(size=3), rng.uniform(0, 2 * side_grasp.ANGLE_TOLERANCE))
        orientation = np.array(pybullet.multiplyTransforms((0, 0, 0), quaternion, (0, 0, 0), turn)[1])
        tolerances = side_grasp.POSITION_TOLERANCE, side_grasp.ANGLE_TOLERANCE
        exact = pw.accept_joints(
            client, robot, q, target, orientation, position_tolerance=tolerances[0], angle_tolerance=tolerances[1]
        )
        fast = pw.joints_accepted(client, robot, q, pw.plain(target), pw.plain(orientation), *tolerances)
        assert fast == (exact is not None)
        decisions.append(fast)
    assert 100 < sum(decisions) < 500


def pretest_spheres(world: st.StowWorld) -> tuple[np.ndarray, np.ndarray]:
    """The pre-test's sphere centres in the grasp link's frame (s, 3) and their radii (s,)."""
    pretest = world._pretest
    assert pretest is not None
    turn = grasp_pretest.rotation(side_grasp.GRASP_ORIENTATION_TUPLES[0])
    return pretest.centres[0] @ turn, pretest.radii


def test_pretest_spheres_lie_inside_the_hand_and_fingers(world):
    """pybullet finds each sphere at least its diameter deep in the hand or a finger (it would
    need to move that far out): the sphere lies inside their collision shapes."""
    client, robot = world.client, world.robot
    pw.pose_arm(client, robot, pw.PANDA_HOME)
    position, quaternion = pw.get_link_pose(client, robot, pw.PANDA_GRASP_LINK)
    turn = grasp_pretest.rotation(quaternion)
    centres, radii = pretest_spheres(world)
    assert len(radii) > 50
    for centre, radius in zip(centres @ turn.T + position, radii):
        shape = pybullet.createCollisionShape(pybullet.GEOM_SPHERE, radius=float(radius), physicsClientId=client)
        points = pybullet.getClosestPoints(
            robot, -1, 0.0, collisionShapeB=shape, collisionShapePositionB=centre.tolist(), physicsClientId=client
        )
        pybullet.removeCollisionShape(shape, physicsClientId=client)
        depth = -min(p[8] for p in points if p[3] in st.PRETEST_LINKS)
        assert depth >= 2 * radius - 1e-4


def test_pretest_claims_only_collisions_pybullet_finds(world):
    """Along the analytic solutions of many grasps in a crowded scene: a candidate the verdict
    says surely collides without posing it does collide and is accepted where its panda_py
    errors decide it, and in a doomed orientation every accepted candidate collides."""
    instance = st.Stow().instance(9_000_003)
    world.pose_scene(instance.obstacles, ((0.0, 0.1), (0.45, 0.2), (-0.55, 0.05)))
    client, robot, tolerances = world.client, world.robot, (side_grasp.POSITION_TOLERANCE, side_grasp.ANGLE_TOLERANCE)
    claims = collections.Counter()
    for x, y, bx, by in grasp_candidates(world, 150, np.random.default_rng(9)):
        world.set_base(bx, by)
        position = side_grasp.grasp_position(x, y)
        seeds = st.table_seeds(world, x - bx, y - by)
        verdict = world.grasp_verdict(position)
        assert verdict is not None
        targets = side_grasp.grasp_targets(client, robot, position, [o for _, o in seeds])
        for stage in (
            side_grasp.own_branch_candidates(seeds, targets),
            side_grasp.other_branch_candidates(seeds, targets, side_grasp.ANALYTIC_Q7_OFFSETS),
        ):
            for q, o in zip(*stage):
                grasp = side_grasp.GRASP_ORIENTATION_TUPLES[o]
                estimate = verdict.unposed_errors(q, o, grasp_pretest.grasp_target(targets[o]))
                accepted = pw.joints_accepted(client, robot, q, tuple(position.tolist()), grasp, *tolerances)
                hit = world.arm_collides()
                if estimate is not None:
                    decided = grasp_pretest.unposed_acceptance(estimate, *tolerances)
                    assert hit and decided in (None, accepted)
                    claims["unposed"] += 1
                if o in verdict.doomed and accepted:
                    assert hit
                    claims["doomed"] += 1
                claims["hit" if hit else "free"] += 1
    assert claims["unposed"] > 300 and claims["doomed"] > 50 and claims["free"] > 50, claims


def test_panda_py_kinematics_give_pybullets_grasp_errors(world):
    """At random joints, panda_py's grasp frame (``GraspKinematics``) is pybullet's within
    FK_MISMATCH; against targets near the angle tolerance (where the angle is well conditioned),
    ``GraspKinematics.errors`` are ``link_pose_error``'s within FK_MISMATCH."""
    kinematics = world._kinematics
    assert kinematics is not None
    client, robot = world.client, world.robot
    world.set_base(0.2, -0.7)
    rng = np.random.default_rng(10)
    inverse = pw.inverse_base_link_pose(client, robot)
    for q in rng.uniform(pw.PANDA_LOWER, pw.PANDA_UPPER, (200, 7)):
        assert max(kinematics.errors(q, grasp_pretest.pybullet_grasp(client, robot, q))) <= grasp_pretest.FK_MISMATCH
        position, quaternion = pw.get_link_pose(client, robot, pw.PANDA_GRASP_LINK)
        goal = tuple((position + rng.normal(scale=0.003, size=3)).tolist())
        turn = pybullet.getQuaternionFromAxisAngle(rng.normal(size=3), rng.uniform(0.05, 0.15))
        grasp = pybullet.multiplyTransforms((0, 0, 0), quaternion.tolist(), (0, 0, 0), turn)[1]
        target = grasp_pretest.grasp_target(pw.analytic_ik_target(client, robot, goal, grasp, inverse))
        errors = pw.link_pose_error(client, robot, pw.PANDA_GRASP_LINK, goal, grasp)
        assert np.allclose(kinematics.errors(q, target), errors, rtol=0, atol=grasp_pretest.FK_MISMATCH)


def test_an_unsound_pretest_does_not_replay():
    """The replay can fail: with the pre-test's spheres swollen 2 cm past the slack, the first
    recorded search draws other outcomes."""
    fixture = json.loads(FIXTURE.read_text())
    domain = st.Stow(**fixture["domain"])
    old = fixture["searches"][0]
    instance = domain.instance(old["seed"])
    world = st.stow_world(domain.crowding)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(grasp_pretest, "PRETEST_SLACK", -0.02)
        world._verdicts.clear()
        new = run_searches(planner_settings(fixture["planner"]), domain, [instance])[0]
    world._verdicts.clear()
    assert new["obstacles"] == old["obstacles"]
    assert new["outcomes"] != old["outcomes"]


def fixture_text(fixture: dict[str, Any]) -> str:
    """The fixture as JSON with one line per search."""
    head = {key: value for key, value in fixture.items() if key != "searches"}
    lines = json.dumps(head, indent=1)[:-2]
    searches = ",\n  ".join(json.dumps(s) for s in fixture["searches"])
    return f'{lines},\n "searches": [\n  {searches}\n ]\n}}\n'


def record(out: Path, recorded_with: str) -> None:
    """Run the searches with the code on the path and write the fixture."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    import gandi_conf
    from gandi.config.schema import register_schema
    from gandi.plan.domains import make_planning_domain

    register_schema()
    with initialize_config_dir(config_dir=str(Path(gandi_conf.__file__).parent), version_base="1.3"):
        cfg = compose("config", overrides=["domain=stow"])
    p = OmegaConf.to_container(cfg.planner, resolve=True)
    assert isinstance(p, dict)
    planner_entry = {key: p[key] for key in ("policy", "k", "reconsider", "reconsider_penalty")}
    planner_entry["budget"] = p["budget"]
    domain = make_planning_domain(cfg.domain)
    assert isinstance(domain, st.Stow)
    domain_entry = {"context": domain.context_mode, "uniform_placements": domain.uniform_placements, "ik": domain.ik}
    instances = [domain.instance(seed) for seed in range(SEED_START, SEED_START + N_SEARCHES)]
    searches = run_searches(planner_settings(planner_entry), domain, instances)
    fixture = {
        "recorded_with": recorded_with,
        "planner": planner_entry,
        "run_seed": RUN_SEED,
        "domain": domain_entry,
        "seed_table": table_fingerprint(st.stow_world(domain.crowding).seed_table),
        "searches": searches,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(fixture_text(fixture))
    print(f"wrote {out}: {sum(s['success'] for s in searches)}/{len(searches)} solved")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="run the searches and write the fixture")
    parser.add_argument("--out", type=Path, default=FIXTURE)
    parser.add_argument(
        "--recorded-with", default="the code on the path", help="what the fixture says it was recorded with"
    )
    args = parser.parse_args()
    if args.record:
        record(args.out, args.recorded_with)
