"""A NumPy stand-in for the part of pygame that :mod:`wmr_gym.rendering` draws ``rgb_array``
frames with, so that a plain ``pip install wmr-gym`` (no ``[render]`` extra) renders too.

It offers what the renderer calls, with pygame's signatures: ``Surface`` (``fill``, ``blit``,
``get_size``), ``Rect`` (``inflate``, anchors), ``draw.line/lines/polygon/circle/rect``,
``font.Font(None, size)`` (``render``, ``size``; a 5x7 bitmap font scaled to the size, the
characters the frame's labels use; any other character is drawn as a hollow box) and
``surfarray.pixels3d``. Shapes are rasterised on pixel centres: a line of width ``w`` covers the
pixels whose signed distance from it lies in ``[-w/2, w/2)`` (``w`` pixels across, flat ends), a filled polygon the pixels inside it (even-odd
rule), a circle the pixels within its radius. The frames are not pygame's pixel for pixel
(anti-aliased text, pygame's own line ends) but show the same things in the same places
(tests/test_rendering.py compares the two). No display: ``human`` rendering needs pygame.
"""

from __future__ import annotations

from typing import Any

import numpy as np

Color = tuple[int, int, int]

_GLYPHS_5X7 = {
    " ": (".....",) * 7,
    "0": (".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."),
    "1": ("..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "2": (".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"),
    "3": ("#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."),
    "4": ("...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."),
    "5": ("#####", "#....", "####.", "....#", "....#", "#...#", ".###."),
    "6": ("..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."),
    "7": ("#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."),
    "8": (".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."),
    "9": (".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."),
    ".": (".....", ".....", ".....", ".....", ".....", ".##..", ".##.."),
    "-": (".....", ".....", ".....", "#####", ".....", ".....", "....."),
    "+": (".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."),
    "=": (".....", ".....", "#####", ".....", "#####", ".....", "....."),
    "(": ("...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."),
    ")": (".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."),
    "t": (".#...", ".#...", "###..", ".#...", ".#...", ".#..#", "..##."),
    "s": (".....", ".....", ".####", "#....", ".###.", "....#", "####."),
    "m": (".....", ".....", "##.#.", "#.#.#", "#.#.#", "#...#", "#...#"),
    "o": (".....", ".....", ".###.", "#...#", "#...#", "#...#", ".###."),
    "r": (".....", ".....", "#.##.", "##..#", "#....", "#....", "#...."),
    "q": (".....", ".....", ".####", "#...#", ".####", "....#", "....#"),
    "u": (".....", ".....", "#...#", "#...#", "#...#", "#..##", ".##.#"),
    "e": (".....", ".....", ".###.", "#...#", "#####", "#....", ".###."),
    "l": (".##..", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "i": ("..#..", ".....", ".##..", "..#..", "..#..", "..#..", ".###."),
    "N": ("#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#"),
    "L": ("#....", "#....", "#....", "#....", "#....", "#....", "#####"),
    "R": ("####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"),
}


def _glyph(ch: str) -> np.ndarray:
    """The 7x5 mask of ``ch`` (a hollow box for a character the font lacks)."""
    rows = _GLYPHS_5X7.get(ch)
    if rows is None:
        box = np.ones((7, 5), dtype=bool)
        box[1:-1, 1:-1] = False
        return box
    return np.array([[c == "#" for c in row] for row in rows], dtype=bool)


class Rect:
    """``pygame.Rect``'s constructor forms, ``inflate`` and the anchors the renderer uses."""

    def __init__(self, *args: Any) -> None:
        if len(args) == 2:
            (x, y), (w, h) = args
        elif len(args) == 1:
            x, y, w, h = args[0]
        else:
            x, y, w, h = args
        self.x, self.y, self.w, self.h = int(x), int(y), int(w), int(h)

    def inflate(self, dx: int, dy: int) -> Rect:
        return Rect(self.x - dx // 2, self.y - dy // 2, self.w + dx, self.h + dy)

    def anchored(self, anchor: str, at: tuple[int, int]) -> Rect:
        """This rect's size placed with its ``anchor`` (pygame's names) at ``at``."""
        x, y = at
        w, h = self.w, self.h
        offsets = {
            "topleft": (0, 0),
            "bottomleft": (0, h),
            "midtop": (w // 2, 0),
            "midleft": (0, h // 2),
            "center": (w // 2, h // 2),
        }
        if anchor not in offsets:
            raise ValueError(f"anchor={anchor!r}: one of {sorted(offsets)}")
        ox, oy = offsets[anchor]
        return Rect(x - ox, y - oy, w, h)


class Surface:
    """An RGB canvas, ``a[y, x]`` (rows top to bottom)."""

    def __init__(self, size: tuple[int, int]) -> None:
        w, h = size
        self.a = np.zeros((h, w, 3), dtype=np.uint8)

    def get_size(self) -> tuple[int, int]:
        return self.a.shape[1], self.a.shape[0]

    def fill(self, color: Color) -> None:
        self.a[...] = color

    def blit(self, img: Text, rect: Rect) -> None:
        """Paint ``img``'s ink at ``rect``'s top left (clipped to the canvas)."""
        h, w = img.mask.shape
        H, W = self.a.shape[:2]
        x0, y0 = rect.x, rect.y
        xs, ys = max(0, -x0), max(0, -y0)
        xe, ye = min(w, W - x0), min(h, H - y0)
        if xe <= xs or ye <= ys:
            return
        region = self.a[y0 + ys : y0 + ye, x0 + xs : x0 + xe]
        region[img.mask[ys:ye, xs:xe]] = img.color

    def paint(self, mask_fn: Any, box: tuple[float, float, float, float], color: Color) -> None:
        """Colour the pixels of ``box`` (x0, y0, x1, y1, inclusive) where ``mask_fn(X, Y)``."""
        H, W = self.a.shape[:2]
        x0, y0 = max(0, int(np.floor(box[0]))), max(0, int(np.floor(box[1])))
        x1, y1 = min(W - 1, int(np.ceil(box[2]))), min(H - 1, int(np.ceil(box[3])))
        if x1 < x0 or y1 < y0:
            return
        Y, X = np.mgrid[y0 : y1 + 1, x0 : x1 + 1]
        self.a[y0 : y1 + 1, x0 : x1 + 1][mask_fn(X, Y)] = color


class Text:
    """A rendered label: its ink mask and colour."""

    def __init__(self, mask: np.ndarray, color: Color) -> None:
        self.mask = mask
        self.color = color

    def get_rect(self, **anchor: tuple[int, int]) -> Rect:
        h, w = self.mask.shape
        r = Rect(0, 0, w, h)
        for name, at in anchor.items():
            r = r.anchored(name, at)
        return r


class _Draw:
    @staticmethod
    def line(s: Surface, color: Color, a: tuple[int, int], b: tuple[int, int], width: int = 1):
        (ax, ay), (bx, by) = a, b
        r = max(width, 1) / 2
        dx, dy = bx - ax, by - ay
        n2 = dx * dx + dy * dy

        def near(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
            if n2 == 0:
                return (X - ax) ** 2 + (Y - ay) ** 2 <= r * r
            t = ((X - ax) * dx + (Y - ay) * dy) / n2  # flat ends, as pygame's thick lines
            d = ((X - ax) * dy - (Y - ay) * dx) / np.sqrt(n2)  # signed distance from the line
            return (-r <= d) & (d < r) & (t >= 0) & (t <= 1)  # ``width`` pixels across

        s.paint(near, (min(ax, bx) - r, min(ay, by) - r, max(ax, bx) + r, max(ay, by) + r), color)

    @staticmethod
    def lines(s: Surface, color: Color, closed: bool, points: list, width: int = 1) -> None:
        pts = list(points)
        if closed:
            pts.append(pts[0])
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            _Draw.line(s, color, a, b, width)

    @staticmethod
    def polygon(s: Surface, color: Color, points: list, width: int = 0) -> None:
        if width:
            _Draw.lines(s, color, True, points, width)
            return
        px = np.array([p[0] for p in points], dtype=float)
        py = np.array([p[1] for p in points], dtype=float)

        def inside(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
            odd = np.zeros(X.shape, dtype=bool)
            for i in range(len(px)):
                x1, y1, x2, y2 = px[i - 1], py[i - 1], px[i], py[i]
                if y1 == y2:
                    continue
                crosses = (y1 > Y) != (y2 > Y)
                x_at = x1 + (Y - y1) * (x2 - x1) / (y2 - y1)
                odd ^= crosses & (X < x_at)
            return odd

        s.paint(inside, (px.min(), py.min(), px.max(), py.max()), color)
        _Draw.lines(s, color, True, points, 1)  # the edges too, as pygame fills them

    @staticmethod
    def circle(s: Surface, color: Color, center: tuple[int, int], radius: int) -> None:
        cx, cy = center
        s.paint(
            lambda X, Y: (X - cx) ** 2 + (Y - cy) ** 2 <= radius * radius,
            (cx - radius, cy - radius, cx + radius, cy + radius),
            color,
        )

    @staticmethod
    def rect(s: Surface, color: Color, rect: Any, width: int = 0) -> None:
        r = rect if isinstance(rect, Rect) else Rect(rect)
        x0, y0, x1, y1 = r.x, r.y, r.x + r.w - 1, r.y + r.h - 1
        if width:
            for a, b in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1))):
                _Draw.line(s, color, a, b, 1)
            for a, b in (((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))):
                _Draw.line(s, color, a, b, 1)
            return
        s.paint(lambda X, Y: np.ones(X.shape, dtype=bool), (x0, y0, x1, y1), color)


class Font:
    """``pygame.font.Font(None, size)``: the 5x7 glyphs, scaled to about pygame's width."""

    def __init__(self, name: None, size: int) -> None:
        self.scale = max(1, round(size / 20))  # pygame's default font: ~6 px a character at 20

    def size(self, text: str) -> tuple[int, int]:
        k = self.scale
        return max(0, len(text) * 6 * k - k), 7 * k

    def render(self, text: str, antialias: bool, color: Color) -> Text:
        k = self.scale
        w, h = self.size(text)
        mask = np.zeros((h, max(w, 1)), dtype=bool)
        for i, ch in enumerate(text):
            g = np.kron(_glyph(ch), np.ones((k, k), dtype=bool))
            mask[:, i * 6 * k : i * 6 * k + 5 * k] = g
        return Text(mask, color)


class _FontModule:
    Font = Font

    @staticmethod
    def init() -> None:
        pass


class _Surfarray:
    @staticmethod
    def pixels3d(s: Surface) -> np.ndarray:
        """The canvas as pygame's ``pixels3d`` gives it: indexed ``[x, y]``."""
        return s.a.transpose(1, 0, 2)


draw = _Draw()
font = _FontModule()
surfarray = _Surfarray()
