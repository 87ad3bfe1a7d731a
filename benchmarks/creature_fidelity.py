"""Fidelity of ``compat`` mode on PyBullet: the coursework framework's own code, side by side.

Seed 001 (``001_e0ca6cfaada6d886.txt``, 4.1-4.4) evolves creatures with a public coursework
framework. This script runs that framework's own modules (``genome``, ``creature``,
``simulation``, and its ``shapes/``) next to evobots' ``creature`` environment in compat mode
on PyBullet, on the same DNA, and compares the root's trajectory position for position:

- **flat**: the framework's ``Simulation.run_creature`` (plane, drop to (0, 0, 2.5), 2400
  steps) against ``terrain.kind = "flat"``;
- **mountain**: the coursework's ``cw-envt.py`` arena built by its own ``make_arena`` and its
  own ``shapes/gaussian_pyramid.urdf`` at (0, 0, -1), the creature dropped at (5, -4, 1) and
  run by the framework's ``update_motors`` and ``update_position`` (the coursework ships no
  mountain loop of its own; this is ``run_creature``'s loop in that arena) against
  ``terrain.kind = "framework-mountain"``, whose mesh evobots generates itself (the script
  first checks that it is the copy's file character for character).

DNA: for every gene-spec variant (``evobots.genomes.creature.GENE_SPEC_VARIANTS``; the
framework's ``Genome.get_gene_spec`` is given that variant's scales, its code otherwise
untouched), ``--random`` seeded random DNAs of 1 to 6 genes, plus the elites in the copy's
``elites/`` folder under their own copies' specs. Per DNA it prints the links, the
framework's distance (flat) or final height (mountain), ours, the largest difference of any
recorded position, and ``identical`` when every position agrees within ``atol = 1e-9``.
Where one does not, 9 drops from heights spread over the start ± 5 mm are run on both
sides and the medians compared: ``within 1%`` or ``DIFFERENT``. Bodies over 64 links after
recurrence are left out (evobots caps them; the framework would load them).

The framework is not installed with evobots: put a public copy's modules in
``.venv-peers/creature-framework/`` (never committed). The copy used for docs/benchmarks.md:
``github.com/Ibrahim-Benkhedda/evolving-creatures`` at
``30ec16cb209c7bc092cab98cfe96ffdb0acb1c8d`` (its ``genome.py``, ``creature.py``,
``simulation.py``, ``cw-envt.py``, ``shapes/gaussian_pyramid.{obj,urdf}``), elites from
``chengjingling/geneticEvolution`` (``elite_0.csv``, spec 1/3-r0.5) and ``Jieoi/GeneticAlgo``
(``0_elite.csv``, spec 1/4); ``SOURCE.txt`` there names them.

    python benchmarks/creature_fidelity.py [--framework DIR] [--random 3] [--json FILE]
                                           [--record DIR]

``--record DIR`` writes each compared trajectory the framework printed (its positions, not
its code) as ``.npz`` files, the test fixtures of ``tests/test_creature_framework.py``.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import json
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DIR = ROOT / ".venv-peers" / "creature-framework"
ATOL = 1e-9
#: The elites of the copy's ``elites/`` folder and the spec of the copy each came from.
ELITE_SPECS = {"chengjingling-elite_0.csv": "1/3-r0.5", "jieoi-0_elite.csv": "1/4"}
MOUNTAIN_START = (5.0, -4.0, 1.0)
PLANE_START = (0.0, 0.0, 2.5)
MAX_LINKS = 64


@contextlib.contextmanager
def _cwd(path: Path) -> Iterator[None]:
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


class Framework:
    """The framework's modules, imported from ``folder``, run in a scratch folder (it writes
    ``temp0.urdf`` into the working directory)."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        sys.path.insert(0, str(folder))
        import creature
        import genome
        import pybullet as p
        import simulation

        self.genome, self.creature, self.simulation, self.p = genome, creature, simulation, p
        self._spec = genome.Genome.get_gene_spec
        self.scratch = Path(tempfile.mkdtemp(prefix="evobots-fidelity-"))
        self.sim = simulation.Simulation()
        self.make_arena = self._arena_function(folder / "cw-envt.py")

    def _arena_function(self, path: Path) -> Any:
        """``make_arena`` of ``cw-envt.py``, which connects a GUI when imported: only its
        function definitions are run, with the module's own imports."""
        tree = ast.parse(path.read_text())
        keep = [n for n in tree.body if isinstance(n, ast.FunctionDef | ast.Import |
                                                   ast.ImportFrom)]
        ns: dict[str, Any] = {}
        exec(compile(ast.Module(body=keep, type_ignores=[]), str(path), "exec"), ns)
        return ns["make_arena"]

    def use_spec(self, scales: np.ndarray) -> None:
        """Give ``Genome.get_gene_spec`` a variant's scales (its keys and order kept)."""
        base = self._spec()

        def spec() -> dict[str, Any]:
            out = {k: dict(v) for k, v in base.items()}
            for i, k in enumerate(out):
                s = float(scales[i])
                out[k]["scale"] = int(s) if s.is_integer() else s
            return out

        self.genome.Genome.get_gene_spec = staticmethod(spec)

    def creature_of(self, dna: np.ndarray) -> tuple[Any, list[Any]]:
        cr = self.creature.Creature(1)
        cr.update_dna([list(map(float, g)) for g in dna])
        positions: list[Any] = []
        record = cr.update_position

        def update_position(pos: Any) -> None:
            positions.append(pos)
            record(pos)

        cr.update_position = update_position
        return cr, positions

    def flat(self, dna: np.ndarray, z: float = 2.5) -> tuple[np.ndarray, float, str, Any]:
        cr, positions = self.creature_of(dna)
        with _cwd(self.scratch):
            if z == 2.5:
                self.sim.run_creature(cr, 2400)
            else:  # the same calls, dropped from another height
                self._loop(cr, self._plane, (0.0, 0.0, z))
        return np.array(positions), float(cr.get_distance_travelled()), cr.to_xml(), cr

    def _plane(self) -> None:
        p, pid = self.p, self.sim.physicsClientId
        p.resetSimulation(physicsClientId=pid)
        p.setPhysicsEngineParameter(enableFileCaching=0, physicsClientId=pid)
        p.setGravity(0, 0, -10, physicsClientId=pid)
        plane_shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=pid)
        p.createMultiBody(plane_shape, plane_shape, physicsClientId=pid)

    def _mountain(self) -> None:
        p, pid = self.p, self.sim.physicsClientId
        p.resetSimulation(physicsClientId=pid)
        p.setPhysicsEngineParameter(enableFileCaching=0, physicsClientId=pid)
        p.setGravity(0, 0, -10, physicsClientId=pid)
        self.make_arena(arena_size=20)
        p.setAdditionalSearchPath(str(self.folder / "shapes"))
        p.loadURDF("gaussian_pyramid.urdf", (0, 0, -1), p.getQuaternionFromEuler((0, 0, 0)),
                   useFixedBase=1)

    def _loop(self, cr: Any, world: Any, start: tuple[float, float, float]) -> None:
        p, pid = self.p, self.sim.physicsClientId
        world()
        with open("temp0.urdf", "w") as f:
            f.write(cr.to_xml())
        cid = p.loadURDF("temp0.urdf", physicsClientId=pid)
        p.resetBasePositionAndOrientation(cid, list(start), [0, 0, 0, 1], physicsClientId=pid)
        for step in range(2400):
            p.stepSimulation(physicsClientId=pid)
            if step % 24 == 0:
                self.sim.update_motors(cid=cid, cr=cr)
            pos, _ = p.getBasePositionAndOrientation(cid, physicsClientId=pid)
            cr.update_position(pos)

    def mountain(self, dna: np.ndarray, z: float = 1.0) -> tuple[np.ndarray, float, str, Any]:
        cr, positions = self.creature_of(dna)
        with _cwd(self.scratch):
            self._loop(cr, self._mountain, (MOUNTAIN_START[0], MOUNTAIN_START[1], z))
        pos = np.array(positions)
        return pos, float(pos[-1, 2]), cr.to_xml(), cr


def ours(dna: np.ndarray, spec: str, ground: str, z: float | None = None
         ) -> tuple[np.ndarray, float, str, int]:
    """evobots' creature environment, compat on PyBullet: (positions, the framework's
    figure, the URDF text, links)."""
    from evobots.config import build_config
    from evobots.runs.experiment import build_environment
    from evobots.sim.pybullet.framework import FrameworkWorld

    sets = ["physics.engine='pybullet'", "physics.mode='compat'", f"dna.gene_spec='{spec}'",
            f"terrain.kind='{'flat' if ground == 'flat' else 'framework-mountain'}'",
            f"dna.max_genes={max(12, len(dna))}", f"dna.max_links={MAX_LINKS}"]
    if z is not None:
        sets.append(f"terrain.start_z={z!r}")
    config, _ = build_config("creature-climb", sets)
    env = build_environment(config)
    genome = env.space.from_genes(dna)
    world = env.framework_world(genome, np.array([0, 0, 0]))
    assert isinstance(world, FrameworkWorld)
    run = world.run(config.physics.seconds)
    figure = run.distance if ground == "flat" else float(run.positions[-1, 2])
    links = len(world.plan.links)
    env.close()
    return run.positions, figure, world.urdf, links


def dnas(n_random: int, folder: Path) -> list[tuple[str, str, np.ndarray]]:
    """(name, spec, genes) of every DNA compared."""
    from evobots.genomes.creature import GENE_SPEC_VARIANTS, gene_scales
    from evobots.robots.creature import decode_dna, expanded_count
    from evobots.sim.dna_csv import read_dna_csv

    out = []
    for spec in GENE_SPEC_VARIANTS:
        rng = np.random.default_rng([1, len(out)])
        made = 0
        while made < n_random:
            k = int(rng.integers(1, 7))
            dna = rng.random((k, 17))
            if expanded_count(decode_dna(dna, gene_scales(spec))) > MAX_LINKS:
                continue
            out.append((f"random-{spec}-{made}", spec, dna))
            made += 1
    for name, spec in ELITE_SPECS.items():
        path = folder / "elites" / name
        if path.exists():
            out.append((name, spec, read_dna_csv(path)))
    return out


def compare(fw: Framework, name: str, spec: str, dna: np.ndarray, ground: str,
            record: Path | None) -> dict[str, Any]:
    from evobots.genomes.creature import gene_scales

    fw.use_spec(gene_scales(spec))
    run = fw.flat if ground == "flat" else fw.mountain
    theirs, their_fig, their_xml, _ = run(dna)
    mine, my_fig, my_xml, links = ours(dna, spec, ground)
    diff = float(np.abs(mine - theirs).max()) if mine.shape == theirs.shape else float("inf")
    row: dict[str, Any] = {"dna": name, "spec": spec, "ground": ground, "links": links,
                           "framework": their_fig, "evobots": my_fig, "max_diff": diff,
                           "urdf_identical": my_xml == their_xml}
    if diff <= ATOL:
        row["verdict"] = "identical"
    else:
        z0 = PLANE_START[2] if ground == "flat" else MOUNTAIN_START[2]
        heights = [z0 + dz for dz in np.linspace(-0.005, 0.005, 9)]
        a = [run(dna, z)[1] for z in heights]
        b = [ours(dna, spec, ground, z)[1] for z in heights]
        ma, mb = float(np.median(a)), float(np.median(b))
        row["median_framework"], row["median_evobots"] = ma, mb
        rel = abs(mb - ma) / max(abs(ma), 1e-12)
        row["verdict"] = "within 1%" if rel <= 0.01 else f"DIFFERENT ({rel:.1%})"
    if record is not None:
        record.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(record / f"{ground}-{name.replace('/', '_')}.npz",
                            dna=dna, spec=spec, ground=ground, positions=theirs,
                            figure=their_fig)
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--framework", type=Path, default=DEFAULT_DIR,
                    help="folder holding the framework's modules (default %(default)s)")
    ap.add_argument("--random", type=int, default=3, help="random DNAs per gene spec")
    ap.add_argument("--grounds", default="flat,mountain")
    ap.add_argument("--json", type=Path, help="write the rows as JSON here")
    ap.add_argument("--record", type=Path, help="write the framework's trajectories here")
    args = ap.parse_args(argv)
    if not (args.framework / "simulation.py").exists():
        print(f"{args.framework}: no framework modules (genome.py, creature.py, "
              "simulation.py, cw-envt.py, shapes/); see this script's docstring")
        return 2
    from evobots.sim.framework_mountain import FrameworkMountain

    fw = Framework(args.framework)
    shipped = (args.framework / "shapes" / "gaussian_pyramid.obj").read_text()
    mesh_same = FrameworkMountain().obj() == shipped
    print(f"mountain mesh: ours {'identical to' if mesh_same else 'DIFFERS from'} "
          f"{args.framework / 'shapes' / 'gaussian_pyramid.obj'}")
    rows = []
    print(f"{'dna':<28} {'spec':<9} {'ground':<9} {'links':>5} {'framework':>19} "
          f"{'evobots':>19} {'max |Δpos|':>10}  verdict")
    for ground in args.grounds.split(","):
        for name, spec, dna in dnas(args.random, args.framework):
            r = compare(fw, name, spec, dna, ground, args.record)
            rows.append(r)
            print(f"{name:<28} {spec:<9} {ground:<9} {r['links']:>5} {r['framework']:>19.15g} "
                  f"{r['evobots']:>19.15g} {r['max_diff']:>10.2e}  {r['verdict']}"
                  + ("" if r["urdf_identical"] else "  (URDF text differs)"))
    bad = [r for r in rows if r["verdict"] not in ("identical", "within 1%")]
    print(f"{len(rows)} comparisons: {sum(r['verdict'] == 'identical' for r in rows)} identical, "
          f"{sum(r['verdict'] == 'within 1%' for r in rows)} within 1%, {len(bad)} different")
    if args.json:
        args.json.write_text(json.dumps({"mesh_identical": mesh_same, "rows": rows},
                                        indent=1) + "\n")
    return 0 if not bad and mesh_same else 1


if __name__ == "__main__":
    raise SystemExit(main())
