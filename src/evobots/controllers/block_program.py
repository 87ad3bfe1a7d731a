"""Runs behaviour strings as motor programs, for a whole batch of robots at once.

Each row of the batch is a flat sequence of blocks (0-based indices into a
:class:`~evobots.controllers.blocks.BlockSet`, padded with -1). Every block is a
time-limited motor program, as on the Scout: its open-loop part is a precomputed table of
(speed, turn rate) per step, and the sensor-driven parts (scan for the brightest or darkest
direction, turn to it; stop when bright enough; turn to a random heading) are a few masked
array operations per step. There is no Python loop over robots.

A block program is a :class:`~evobots.controllers.base.Controller` like any other: its
inputs are the light sensor's reading and the robot's heading, its outputs the forward speed
(px/s) and turn rate (rad/s) of seed 000's field robot, and it is stateful (a block's clock,
its scan's best heading), so it is made anew for every episode. :class:`BlocksEncoding`
turns behaviour strings (genomes) into block programs.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from ..genomes import PAD, IntSpace
from ..keys import rng_for
from ..settings import Section
from .base import Controller, ControllerIO, Encoding, at_most
from .blocks import BlockSet, BlockSetName, format_sequence, get_block_set

#: Stream of rng_for used for the random blocks (random turns, random zig zag).
RANDOM_BLOCKS_STREAM = 3

OPEN, SEEK, STOP, RANDOM_TURN, IDLE = 0, 1, 2, 3, 4
_KINDS = {"open": OPEN, "seek": SEEK, "stop_if_bright": STOP, "random_turn": RANDOM_TURN}


def _steps(seconds: float, dt: float) -> int:
    return int(round(seconds / dt))


def _align_rate(seconds: float) -> float:
    """Turn rate that covers half a turn in ``seconds``."""
    return np.pi / max(seconds, 1e-9)


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


class BlockProgram(Controller):
    """The motor commands of a batch of block sequences, one step at a time.

    ``randoms`` (same shape as ``sequences``, uniform in [0, 1)) feeds the random blocks; it
    comes from each individual's own evaluation key, so results never depend on batching.
    ``bright_level`` is the sensor reading that counts as "bright enough".
    """

    def __init__(self, blocks: BlockSet, sequences: np.ndarray, dt: float,
                 bright_level: float, randoms: np.ndarray | None = None) -> None:
        seq = np.asarray(sequences, dtype=np.int64)
        self._args = (blocks, seq, dt, bright_level, randoms)
        if seq.ndim != 2:
            raise ValueError("sequences must be a 2-D array")
        k = len(blocks)
        if seq.size and (seq.max() >= k or seq.min() < -1):
            raise ValueError(f"block indices must be in 0..{k - 1} (or -1 padding)")
        self.dt = dt
        self.bright_level = bright_level
        n, length = seq.shape
        # Column `length` is a sentinel "idle" block, and padding becomes idle too.
        self.seq = np.concatenate([np.where(seq < 0, k, seq), np.full((n, 1), k)], axis=1)
        self.rows = np.arange(n)

        dur = np.array([_steps(b.seconds, dt) for b in blocks.blocks] + [1], dtype=np.int64)
        width = int(dur.max())
        self.last_col = width - 1
        self.v_tab = np.zeros((k + 1, width))
        self.w_tab = np.zeros((k + 1, width))
        self.kind = np.full(k + 1, IDLE, dtype=np.int64)
        self.sign = np.ones(k + 1)
        self.scan = np.zeros(k + 1, dtype=np.int64)
        self.align_end = np.zeros(k + 1, dtype=np.int64)
        self.jitter = np.zeros(k + 1, dtype=bool)
        # Top turn rate while turning to a target heading (seek and random-turn blocks).
        self.rate = np.zeros(k + 1)
        for i, b in enumerate(blocks.blocks):
            m = b.motion
            self.kind[i] = _KINDS[m.kind]
            self.jitter[i] = m.random
            if m.kind == "open":
                pos = 0
                for s in m.segments:
                    end = min(pos + _steps(s.seconds, dt), dur[i])
                    self.v_tab[i, pos:end], self.w_tab[i, pos:end] = s.v, s.w
                    pos = end
            elif m.kind == "seek":
                scan = _steps(m.scan, dt)
                self.scan[i] = scan
                self.align_end[i] = scan + _steps(m.align, dt)
                self.sign[i] = 1.0 if m.target == "bright" else -1.0
                # One full turn over the scan, whatever its length; then fast enough to
                # reach any heading (at most half a turn away) within the align time.
                self.w_tab[i, :scan] = 2.0 * np.pi / (scan * dt)
                self.rate[i] = _align_rate(m.align)
                self.v_tab[i, self.align_end[i] : dur[i]] = m.v
            elif m.kind == "random_turn":
                self.align_end[i] = _steps(m.align, dt)
                self.rate[i] = _align_rate(m.align)
                self.v_tab[i, self.align_end[i] : dur[i]] = m.v
        # The idle block never ends.
        dur[k] = np.iinfo(np.int64).max // 4
        self.dur = dur
        self.n_steps = int(np.where(seq >= 0, dur[np.clip(seq, 0, k)], 0).sum(axis=1).max()
                           if n else 0)
        self.randoms = (np.zeros((n, length + 1)) if randoms is None else
                        np.concatenate([np.asarray(randoms, dtype=np.float64).reshape(n, length),
                                        np.zeros((n, 1))], axis=1))
        self.any_kind = {kd: bool(np.isin(self.seq, np.nonzero(self.kind == kd)[0]).any())
                         for kd in (SEEK, STOP, RANDOM_TURN)}
        self.any_jitter = bool(self.jitter[self.seq].any())

        self.ptr = np.zeros(n, dtype=np.int64)
        self.phase = np.zeros(n, dtype=np.int64)
        self.halted = np.zeros(n, dtype=bool)
        self.best = np.full(n, -np.inf)
        self.target = np.zeros(n)

    @property
    def n(self) -> int:
        return len(self.rows)

    @property
    def n_outputs(self) -> int:
        return 2

    @property
    def duration(self) -> float:
        """Seconds until the longest program of the batch has ended."""
        return self.n_steps * self.dt

    def take(self, rows: np.ndarray) -> BlockProgram:
        blocks, seq, dt, bright, randoms = self._args
        return BlockProgram(blocks, seq[rows], dt, bright,
                            None if randoms is None else np.asarray(randoms)[rows])

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        """``sensors`` columns: light reading, heading (rad); outputs: speed, turn rate.
        One call is one step of ``dt``: the programs keep their own clocks."""
        v, w = self.command(sensors[:, 0], sensors[:, 1])
        return np.stack([v, w], axis=1)

    def command(self, reading: np.ndarray,
                heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forward speed (px/s) and turn rate (rad/s, positive = left) of every robot."""
        b = self.seq[self.rows, self.ptr]
        ph = self.phase
        # A robot whose string has ended idles for ever; its clock runs past the tables.
        col = np.minimum(ph, self.last_col)
        v = self.v_tab[b, col]
        w = self.w_tab[b, col]
        kind = self.kind[b]
        if self.any_jitter:
            jit = self.jitter[b]
            scale = 0.25 + 1.5 * self.randoms[self.rows, self.ptr]
            w = np.where(jit, w * scale, w)
        if self.any_kind[SEEK]:
            seek = kind == SEEK
            first = seek & (ph == 0)
            self.best[first] = -np.inf
            score = reading * self.sign[b]
            better = seek & (ph < self.scan[b]) & (score > self.best)
            self.best[better] = score[better]
            self.target[better] = heading[better]
        if self.any_kind[RANDOM_TURN]:
            start = (kind == RANDOM_TURN) & (ph == 0)
            turn = (self.randoms[self.rows, self.ptr] * 2.0 - 1.0) * np.pi
            self.target[start] = heading[start] + turn[start]
        if self.any_kind[SEEK] or self.any_kind[RANDOM_TURN]:
            aligning = ((kind == SEEK) | (kind == RANDOM_TURN)) & (ph >= self.scan[b]) & (
                ph < self.align_end[b])
            if aligning.any():
                err = _wrap(self.target - heading)
                rate = self.rate[b]
                turn_w = np.minimum(np.maximum(err / self.dt, -rate), rate)
                w = np.where(aligning, turn_w, w)
        if self.any_kind[STOP]:
            check = (kind == STOP) & (ph == 0)
            self.halted |= check & (reading >= self.bright_level)
        if self.halted.any():
            v = np.where(self.halted, 0.0, v)
            w = np.where(self.halted, 0.0, w)
        # Advance every robot's clock; a finished block hands over to the next one.
        self.phase = ph + 1
        done = self.phase >= self.dur[b]
        self.ptr = self.ptr + done
        self.phase[done] = 0
        return v, w


class BlocksSettings(Section):
    """``[controller] kind = "blocks"``: the block alphabet and the string length."""

    kind: Literal["blocks"] = "blocks"
    blocks: BlockSetName = "light-ga"
    #: Number of blocks in a string (the seed uses 4-7).
    length: int = Field(6, ge=1, le=64)
    #: Set below ``length`` to let strings vary in length between the two.
    min_length: int | None = Field(None, ge=1, le=64)

    @model_validator(mode="after")
    def _min_not_above_length(self) -> BlocksSettings:
        if self.min_length is not None:
            at_most("min_length", self.min_length, "length", self.length)
        return self


class BlocksEncoding(Encoding):
    """Behaviour strings (symbols 0..K-1 for B01..BK, padded with -1) as block programs."""

    Settings = BlocksSettings

    def __init__(self, settings: BlocksSettings, io: ControllerIO) -> None:
        super().__init__(settings, io)
        self.blocks = get_block_set(settings.blocks)

    @property
    def space(self) -> IntSpace:
        s = self.settings
        return IntSpace.uniform(len(self.blocks), s.length, s.min_length)

    def randoms(self, keys: np.ndarray | None, width: int) -> np.ndarray | None:
        """The random blocks' numbers of each individual, from its own evaluation key."""
        if not self.blocks.has_random or keys is None:
            return None
        return (np.stack([rng_for(k, RANDOM_BLOCKS_STREAM).random(width) for k in keys])
                if len(keys) else np.zeros((0, width)))

    def controller(self, genomes: np.ndarray, keys: np.ndarray | None = None) -> BlockProgram:
        genomes = np.atleast_2d(genomes)
        return BlockProgram(self.blocks, genomes, self.io.dt, 1.0,
                            self.randoms(keys, genomes.shape[1]))

    def behaviour(self, genome: np.ndarray) -> str:
        return format_sequence([int(g) + 1 for g in genome if g != PAD])

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        return {
            "behaviour": self.behaviour(genome),
            "blocks": [self.blocks.blocks[int(g)].name for g in genome if g != PAD],
            "block_set": self.blocks.name,
        }
