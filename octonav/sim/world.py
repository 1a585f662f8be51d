"""A simulated world for the sensors: terrain and obstacles as meshes in an Open3D raycaster."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, cast

import numpy as np
import open3d as o3d
from numpy.typing import NDArray

from octonav.sim.scenario import Box, Cylinder, Scenario, Wall

GROUND_ID = -1  # obstacle index of a ray that hit the terrain
NO_HIT = -2  # obstacle index of a ray that hit nothing
CYLINDER_FACETS = 96  # facet error r·(1 − cos(π/96)) ≈ 5e-4·r
TERRAIN_MARGIN_M = 20.0  # terrain extends this far beyond start, target and obstacles
ROUGH_CELL_M = 0.1  # vertex spacing of the rough terrain mesh
ROUGH_AMPLITUDE_M = 0.015  # gently rough: a few centimetres peak to peak

Mesh = tuple[NDArray[np.float32], NDArray[np.uint32]]

# An Open3D tensor copying a NumPy array (its dtype, on CPU:0). Open3D's stubs declare `dtype`
# and `device` of `Tensor(np_array, dtype, device)` required; the binding defaults both.
_tensor = cast(Callable[[NDArray[Any]], o3d.core.Tensor], o3d.core.Tensor)


class WorldError(ValueError):
    """A world that cannot be built or cast into (bad rays, empty extent)."""


@dataclass(frozen=True)
class Terrain:
    """Ground z(x, y) in the map frame: flat, a plane rising along `slope_axis`, or gently rough."""

    kind: Literal["flat", "sloped", "rough"] = "flat"
    slope_deg: float = 0.0
    slope_axis: tuple[float, float] = (0.0, 1.0)  # unit map direction in which the ground rises
    extent: tuple[float, float, float, float] = (
        -20.0,
        20.0,
        -20.0,
        20.0,
    )  # xmin xmax ymin ymax (m)
    amplitude_m: float = ROUGH_AMPLITUDE_M
    seed: int = 0

    def height(
        self, x: NDArray[np.float64] | float, y: NDArray[np.float64] | float
    ) -> NDArray[np.float64]:
        """Terrain z (m) at map (x, y)."""
        x_arr, y_arr = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        if self.kind == "flat":
            return np.zeros(np.broadcast(x_arr, y_arr).shape)
        if self.kind == "sloped":
            grade = np.tan(np.radians(self.slope_deg))
            return grade * (x_arr * self.slope_axis[0] + y_arr * self.slope_axis[1])
        rng = np.random.default_rng(self.seed)
        z = np.zeros(np.broadcast(x_arr, y_arr).shape)
        for _ in range(6):  # a few long-wavelength waves: gently rough, smooth at the cell scale
            kx, ky = rng.uniform(-1.0, 1.0, 2) * 2.0 * np.pi / rng.uniform(1.5, 4.0)
            z += np.sin(kx * x_arr + ky * y_arr + rng.uniform(0.0, 2.0 * np.pi))
        return self.amplitude_m / 2.0 * z / np.sqrt(3.0)

    def mesh(self) -> Mesh:
        """Triangles covering the extent: 2 for a plane, a grid of ROUGH_CELL_M for rough ground."""
        xmin, xmax, ymin, ymax = self.extent
        if xmin >= xmax or ymin >= ymax:
            raise WorldError(f"terrain extent {self.extent} is empty")
        n = 2 if self.kind != "rough" else None
        nx = n or int(np.ceil((xmax - xmin) / ROUGH_CELL_M)) + 1
        ny = n or int(np.ceil((ymax - ymin) / ROUGH_CELL_M)) + 1
        gx, gy = np.meshgrid(
            np.linspace(xmin, xmax, nx), np.linspace(ymin, ymax, ny), indexing="ij"
        )
        vertices = np.column_stack([gx.ravel(), gy.ravel(), self.height(gx, gy).ravel()])
        i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
        a = (i * ny + j).ravel()
        b, c, d = a + ny, a + ny + 1, a + 1
        triangles = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
        return vertices.astype(np.float32), triangles.astype(np.uint32)


def cylinder_mesh(x: float, y: float, r: float, z0: float, z1: float) -> Mesh:
    """A closed vertical cylinder of radius r (m) from z0 to z1, centred at (x, y)."""
    angles = np.linspace(0.0, 2.0 * np.pi, CYLINDER_FACETS, endpoint=False)
    # Vertices at r/√cos(π/n), facet middles at r·√cos(π/n): the surface stays within ±7e-5·r of r.
    rv = r / np.cos(np.pi / CYLINDER_FACETS) ** 0.5
    ring = np.column_stack([x + rv * np.cos(angles), y + rv * np.sin(angles)])
    n = CYLINDER_FACETS
    vertices = np.vstack(
        [
            np.column_stack([ring, np.full(n, z0)]),
            np.column_stack([ring, np.full(n, z1)]),
            [[x, y, z0], [x, y, z1]],
        ]
    )
    k = np.arange(n)
    k1 = (k + 1) % n
    sides = np.concatenate([np.column_stack([k, k1, n + k1]), np.column_stack([k, n + k1, n + k])])
    bottom = np.column_stack([np.full(n, 2 * n), k1, k])
    top = np.column_stack([np.full(n, 2 * n + 1), n + k, n + k1])
    return vertices.astype(np.float32), np.concatenate([sides, bottom, top]).astype(np.uint32)


def box_mesh(x: float, y: float, yaw: float, size: tuple[float, float, float], z0: float) -> Mesh:
    """A box l × w × h (m) standing on z0, centred at (x, y), turned by yaw (rad)."""
    length, width, height = size
    corners = np.array(
        [[sx * length / 2, sy * width / 2] for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    )
    c, s = np.cos(yaw), np.sin(yaw)
    xy = corners @ np.array([[c, s], [-s, c]]) + np.array([x, y])
    vertices = np.vstack(
        [np.column_stack([xy, np.full(4, z0)]), np.column_stack([xy, np.full(4, z0 + height)])]
    )
    faces = [(0, 2, 1), (0, 3, 2), (4, 5, 6), (4, 6, 7)]  # bottom, top
    for k in range(4):
        k1 = (k + 1) % 4
        faces += [(k, k1, 4 + k1), (k, 4 + k1, 4 + k)]
    return vertices.astype(np.float32), np.array(faces, dtype=np.uint32)


@dataclass(frozen=True)
class CastResult:
    """Per ray: distance in units of its direction's length, obstacle index, surface normal."""

    t_hit: NDArray[np.float32]  # inf where nothing was hit
    obstacle: NDArray[np.int32]  # index into World.obstacles, GROUND_ID, or NO_HIT
    normal: NDArray[np.float32]  # (N, 3) unit surface normal at the hit (map frame)


@dataclass
class World:
    """Terrain plus obstacles: static ones in one raycasting scene, moving ones rebuilt per time."""

    terrain: Terrain
    obstacles: list[Cylinder | Box | Wall]
    sink_m: float = 0.05  # obstacles start this far below the terrain so slopes leave no gap
    _static: o3d.t.geometry.RaycastingScene = field(init=False, repr=False)
    _static_ids: dict[int, int] = field(init=False, repr=False)
    _moving: list[int] = field(init=False, repr=False)
    _dynamic_cache: tuple[float, o3d.t.geometry.RaycastingScene, dict[int, int]] | None = field(
        init=False, repr=False, default=None
    )

    def __post_init__(self) -> None:
        self._static = o3d.t.geometry.RaycastingScene()
        self._static_ids = {self._add(self._static, self.terrain.mesh()): GROUND_ID}
        self._moving = []
        for index, obstacle in enumerate(self.obstacles):
            if _is_moving(obstacle):
                self._moving.append(index)
            else:
                self._static_ids[self._add(self._static, self.obstacle_mesh(index, 0.0))] = index

    @staticmethod
    def _add(scene: o3d.t.geometry.RaycastingScene, mesh: Mesh) -> int:
        vertices, triangles = mesh
        return int(scene.add_triangles(_tensor(vertices), _tensor(triangles)))

    def obstacle_mesh(self, index: int, t: float) -> Mesh:
        """The mesh of obstacle `index` at time t (s)."""
        obstacle = self.obstacles[index]
        if isinstance(obstacle, Cylinder):
            x, y = obstacle.x + obstacle.vx * t, obstacle.y + obstacle.vy * t
            z0 = float(self.terrain.height(x, y)) - self.sink_m
            return cylinder_mesh(x, y, obstacle.r, z0, z0 + self.sink_m + obstacle.height)
        if isinstance(obstacle, Box):
            z0 = float(self.terrain.height(obstacle.x, obstacle.y)) - self.sink_m
            size = (obstacle.size[0], obstacle.size[1], obstacle.size[2] + self.sink_m)
            return box_mesh(obstacle.x, obstacle.y, np.radians(obstacle.yaw_deg), size, z0)
        a, b = np.array(obstacle.start), np.array(obstacle.end)
        centre = (a + b) / 2.0
        length = float(np.hypot(*(b - a)))
        z0 = float(self.terrain.height(*centre)) - self.sink_m
        size = (length, obstacle.thickness, obstacle.height + self.sink_m)
        return box_mesh(
            float(centre[0]), float(centre[1]), float(np.arctan2(*(b - a)[::-1])), size, z0
        )

    def _dynamic(self, t: float) -> tuple[o3d.t.geometry.RaycastingScene, dict[int, int]] | None:
        if not self._moving:
            return None
        if self._dynamic_cache is None or self._dynamic_cache[0] != t:
            scene = o3d.t.geometry.RaycastingScene()
            ids = {self._add(scene, self.obstacle_mesh(i, t)): i for i in self._moving}
            self._dynamic_cache = (t, scene, ids)
        return self._dynamic_cache[1], self._dynamic_cache[2]

    def cast(
        self, origins: NDArray[np.floating], directions: NDArray[np.floating], t: float = 0.0
    ) -> CastResult:
        """Cast rays (map frame; N origins or one, N directions) against the world at time t (s)."""
        directions = np.asarray(directions, dtype=np.float32).reshape(-1, 3)
        origins = np.broadcast_to(np.asarray(origins, dtype=np.float32), directions.shape)
        if not (np.isfinite(origins).all() and np.isfinite(directions).all()):
            raise WorldError("rays contain NaN or inf")
        rays = _tensor(np.ascontiguousarray(np.hstack([origins, directions])))
        t_hit, index, normal = self._cast_scene(self._static, self._static_ids, rays)
        dynamic = self._dynamic(t)
        if dynamic is not None:
            t_dyn, index_dyn, normal_dyn = self._cast_scene(*dynamic, rays)
            closer = t_dyn < t_hit
            t_hit = np.where(closer, t_dyn, t_hit)
            index = np.where(closer, index_dyn, index)
            normal = np.where(closer[:, None], normal_dyn, normal)
        return CastResult(t_hit=t_hit, obstacle=index.astype(np.int32), normal=normal)

    @staticmethod
    def _cast_scene(
        scene: o3d.t.geometry.RaycastingScene, ids: dict[int, int], rays: o3d.core.Tensor
    ) -> tuple[NDArray[np.float32], NDArray[np.int32], NDArray[np.float32]]:
        answer = scene.cast_rays(rays)
        t_hit = answer["t_hit"].numpy()
        geometry = answer["geometry_ids"].numpy().astype(np.int64)
        lookup = np.full(max(ids) + 2, NO_HIT, dtype=np.int32)
        for gid, obstacle in ids.items():
            lookup[gid] = obstacle
        index = np.where(
            geometry == o3d.t.geometry.RaycastingScene.INVALID_ID,
            NO_HIT,
            lookup[np.minimum(geometry, len(lookup) - 1)],
        )
        return t_hit, index.astype(np.int32), answer["primitive_normals"].numpy()

    def ground_height(self, x: float, y: float) -> float:
        """Terrain z (m) under map (x, y): where base_link stands."""
        return float(self.terrain.height(x, y))

    def truth_at(self, t: float) -> list[dict[str, object]]:
        """Every obstacle in the map frame at time t: shape, pose, size, velocity (truth.json)."""
        out: list[dict[str, object]] = []
        for index, obstacle in enumerate(self.obstacles):
            item: dict[str, object] = {"id": index, **obstacle.model_dump()}
            if isinstance(obstacle, Cylinder):
                item["x"] = obstacle.x + obstacle.vx * t
                item["y"] = obstacle.y + obstacle.vy * t
            out.append(item)
        return out


def _is_moving(obstacle: Cylinder | Box | Wall) -> bool:
    return isinstance(obstacle, Cylinder) and (obstacle.vx != 0.0 or obstacle.vy != 0.0)


def terrain_for(scenario: Scenario, *, margin_m: float = TERRAIN_MARGIN_M) -> Terrain:
    """The scenario's ground over a box around start, target and obstacles (+ margin)."""
    points = [scenario.start, scenario.target]
    for obstacle in scenario.obstacles:
        if isinstance(obstacle, Wall):
            points += [obstacle.start, obstacle.end]
        else:
            points.append((obstacle.x, obstacle.y))
    xy = np.array(points, dtype=np.float64)
    lo, hi = xy.min(axis=0) - margin_m, xy.max(axis=0) + margin_m
    yaw = scenario.yaw
    return Terrain(
        kind=scenario.ground,
        slope_deg=scenario.slope_deg,
        slope_axis=(float(np.cos(yaw)), float(np.sin(yaw))),
        extent=(float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])),
    )


def build_world(scenario: Scenario) -> World:
    """The scenario as a raycastable world: its ground and every obstacle (movers on their line)."""
    return World(terrain=terrain_for(scenario), obstacles=list(scenario.obstacles))


__all__ = [
    "GROUND_ID",
    "NO_HIT",
    "CastResult",
    "Terrain",
    "World",
    "WorldError",
    "build_world",
    "box_mesh",
    "cylinder_mesh",
    "terrain_for",
]
