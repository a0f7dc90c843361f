"""Read a BVH file: HIERARCHY (ROOT, JOINT, End Site, OFFSET, CHANNELS) and MOTION (Frames,
Frame Time, one line of values per frame). Every problem is a BvhError naming the line.

The reader keeps the file's values: degrees, the file's units and axes, the literal Frame Time.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from reachctl.controller.errors import BvhError, InputError
from reachctl.controller.mocap.clip import AXES, END_SUFFIX, Clip, Node, Skeleton

CHANNEL_NAMES = tuple(f"{a}{kind}" for kind in ("position", "rotation") for a in AXES)
_TOKEN = re.compile(r"[{}]|[^\s{}]+")


class _Tokens:
    """The hierarchy's tokens with their line numbers, read one at a time."""

    def __init__(self, lines: list[str], source: str) -> None:
        self.items: list[tuple[str, int]] = []
        self.source = source
        self.motion_line = 0
        for number, line in enumerate(lines, start=1):
            if line.strip() == "MOTION":
                self.motion_line = number
                break
            self.items.extend((tok, number) for tok in _TOKEN.findall(line))
        self.pos = 0
        self.last_line = self.items[-1][1] if self.items else 1

    def error(self, line: int, problem: str) -> BvhError:
        return BvhError(self.source, line, problem)

    def next(self, expected: str) -> tuple[str, int]:
        if self.pos >= len(self.items):
            where = self.motion_line or self.last_line
            raise self.error(where, f"the hierarchy ends where {expected} was expected")
        item = self.items[self.pos]
        self.pos += 1
        return item

    def peek(self) -> tuple[str, int] | None:
        return self.items[self.pos] if self.pos < len(self.items) else None

    def expect(self, word: str) -> int:
        token, line = self.next(repr(word))
        if token != word:
            raise self.error(line, f"unknown token {token!r} (expected {word!r})")
        return line

    def number(self, what: str) -> float:
        token, line = self.next(what)
        try:
            value = float(token)
        except ValueError:
            raise self.error(line, f"{what} must be a number, got {token!r}") from None
        if not math.isfinite(value):
            raise self.error(line, f"{what} must be finite, got {token!r}")
        return value


class _Builder:
    """The nodes read so far."""

    def __init__(self, tokens: _Tokens) -> None:
        self.tokens = tokens
        self.nodes: list[Node] = []
        self.columns = 0

    def add(self, node: Node) -> int:
        if any(n.name == node.name for n in self.nodes):
            raise self.tokens.error(node.line, f"a second node named {node.name!r}")
        self.nodes.append(node)
        return len(self.nodes) - 1

    def offset(self) -> np.ndarray:
        self.tokens.expect("OFFSET")
        return np.array([self.tokens.number(f"OFFSET {a}") for a in AXES])

    def channels(self) -> tuple[str, ...]:
        token, line = self.tokens.next("'CHANNELS'")
        if token != "CHANNELS":
            raise self.tokens.error(line, f"unknown token {token!r} (expected 'CHANNELS')")
        count = self.tokens.number("the number of channels")
        if count != int(count) or not 0 <= count <= 6:
            raise self.tokens.error(line, f"the number of channels must be 0 to 6, got {count:g}")
        names = []
        for _ in range(int(count)):
            name, at = self.tokens.next("a channel name")
            if name not in CHANNEL_NAMES:
                raise self.tokens.error(
                    at, f"unknown channel {name!r} (allowed: {', '.join(CHANNEL_NAMES)})"
                )
            if name in names:
                raise self.tokens.error(at, f"channel {name!r} given twice")
            names.append(name)
        return tuple(names)

    def joint(self, parent: int, line: int) -> None:
        """A ROOT or JOINT after its keyword: name, '{', OFFSET, CHANNELS, children, '}'."""
        name_token, name_line = self.tokens.next("a joint name")
        if name_token in ("{", "}"):
            raise self.tokens.error(name_line, "a joint without a name")
        self.tokens.expect("{")
        offset = self.offset()
        channels = self.channels()
        node = Node(name_token, parent, offset, channels, self.columns, line=line)
        index = self.add(node)
        self.columns += len(channels)
        self.children(index, name_token, line)

    def end_site(self, parent: int, line: int) -> None:
        self.tokens.expect("Site")
        self.tokens.expect("{")
        offset = self.offset()
        name = self.nodes[parent].name + END_SUFFIX
        self.add(Node(name, parent, offset, (), self.columns, end_site=True, line=line))
        self.close(name, line)

    def children(self, index: int, name: str, opened: int) -> None:
        while True:
            item = self.tokens.peek()
            if item is None:
                raise self.missing_brace(name, opened)
            token, line = item
            self.tokens.pos += 1
            if token == "}":
                return
            if token == "JOINT":
                self.joint(index, line)
            elif token == "End":
                self.end_site(index, line)
            else:
                raise self.tokens.error(
                    line, f"unknown token {token!r} (expected JOINT, End Site or '}}')"
                )

    def close(self, name: str, opened: int) -> None:
        item = self.tokens.peek()
        if item is None:
            raise self.missing_brace(name, opened)
        token, line = item
        self.tokens.pos += 1
        if token != "}":
            raise self.tokens.error(line, f"unknown token {token!r} (expected '}}')")

    def missing_brace(self, name: str, opened: int) -> BvhError:
        where = self.tokens.motion_line or self.tokens.last_line
        return self.tokens.error(where, f"missing '}}' closing {name!r} (opened on line {opened})")


def _hierarchy(lines: list[str], source: str) -> tuple[Skeleton, int]:
    """The skeleton and the line number of MOTION."""
    tokens = _Tokens(lines, source)
    tokens.expect("HIERARCHY")
    builder = _Builder(tokens)
    line = tokens.expect("ROOT")
    builder.joint(-1, line)
    extra = tokens.peek()
    if extra is not None:
        raise tokens.error(extra[1], f"unknown token {extra[0]!r} after the root joint's '}}'")
    if not tokens.motion_line:
        raise tokens.error(len(lines), "no MOTION section")
    return Skeleton(tuple(builder.nodes), builder.columns), tokens.motion_line


def _header(lines: list[str], at: int, label: str, source: str) -> tuple[float, int]:
    """The value of the ``label`` line (``Frames:``, ``Frame Time:``) at or after ``at``."""
    while at < len(lines) and not lines[at].strip():
        at += 1
    text = lines[at].strip() if at < len(lines) else ""
    if not text.startswith(label):
        raise BvhError(source, at + 1, f"expected {label!r}, got {text[:40]!r}")
    value = text[len(label) :].strip()
    try:
        number = float(value)
    except ValueError:
        raise BvhError(source, at + 1, f"{label} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise BvhError(source, at + 1, f"{label} must be finite, got {value!r}")
    return number, at + 1


def _motion(
    lines: list[str], start: int, skeleton: Skeleton, source: str
) -> tuple[np.ndarray, float]:
    frames, at = _header(lines, start, "Frames:", source)
    if frames != int(frames) or frames < 1:
        raise BvhError(source, at, f"Frames: must be a positive whole number, got {frames:g}")
    frame_time, at = _header(lines, at, "Frame Time:", source)
    if frame_time <= 0:
        raise BvhError(source, at, f"Frame Time: must be positive seconds, got {frame_time:g}")
    rows = [(k + 1, line) for k, line in enumerate(lines[at:], start=at) if line.strip()]
    if len(rows) != int(frames):
        where = rows[int(frames)][0] if len(rows) > frames else len(lines)
        raise BvhError(source, where, f"Frames: says {int(frames)}, the file has {len(rows)}")
    count = skeleton.channel_count
    motion = np.empty((len(rows), count))
    for k, (number, line) in enumerate(rows):
        values = line.split()
        if len(values) != count:
            raise BvhError(
                source, number, f"frame {k} has {len(values)} values, the channels need {count}"
            )
        try:
            motion[k] = [float(v) for v in values]
        except ValueError:
            bad = next(v for v in values if not _is_number(v))
            raise BvhError(source, number, f"frame {k}: {bad!r} is not a number") from None
        if not np.isfinite(motion[k]).all():
            column = int(np.flatnonzero(~np.isfinite(motion[k]))[0])
            raise BvhError(
                source, number, f"frame {k}: value {column + 1} is {values[column]!r}, not finite"
            )
    motion.setflags(write=False)
    return motion, frame_time


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def parse_bvh(text: str, source: str = "<bvh>") -> Clip:
    """The clip in BVH ``text``; ``source`` names it in errors."""
    lines = text.splitlines()
    skeleton, motion_line = _hierarchy(lines, source)
    motion, frame_time = _motion(lines, motion_line, skeleton, source)
    return Clip(skeleton, motion, frame_time)


def read_bvh(path: str | Path) -> Clip:
    """The clip of the BVH file ``path``."""
    file = Path(path)
    try:
        text = file.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{file}: cannot be read ({exc.__class__.__name__}: {exc})") from None
    clip = parse_bvh(text, str(file))
    return Clip(clip.skeleton, clip.motion, clip.frame_time, file)
