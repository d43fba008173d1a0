"""The 468-vertex MediaPipe face-mesh topology: triangles and semantic contours from its edge lists.

MediaPipe publishes the mesh only as edge sets (face_mesh_connections.py, Apache-2.0). We read that
file as data (ast, never imported), find the triangular faces of the tessellation's edge graph and
orient them consistently; contours (lips, eyes, brows, irises, nose, oval) become vertex index sets.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

N_LANDMARKS = 468


@dataclass(frozen=True)
class Connections:
    """Edge sets by name, e.g. 'FACEMESH_TESSELATION' -> (e, 2) int32, as published."""

    edges: dict[str, np.ndarray]

    def vertices(self, name: str) -> np.ndarray:
        """Sorted unique vertex indices of the edge set `name` (e.g. 'FACEMESH_LIPS')."""
        return np.unique(self.edges[name])


def parse_connections(source: str) -> Connections:
    """Parse face_mesh_connections.py source text: every `NAME = frozenset([(a, b), ...])` literal.

    Unions (`frozenset().union(*[...])`) are resolved from the names already read.
    """
    edges: dict[str, np.ndarray] = {}
    for node in ast.parse(source).body:
        if not (isinstance(node, ast.Assign) and len(node.targets) == 1
                and isinstance(node.targets[0], ast.Name)):
            continue
        name, value = node.targets[0].id, node.value
        if isinstance(value, ast.Call) and isinstance(value.func, ast.Name) and value.args:
            pairs = ast.literal_eval(value.args[0])
            edges[name] = np.asarray(sorted(pairs), dtype=np.int32).reshape(-1, 2)
        elif isinstance(value, ast.Call) and value.args and isinstance(value.args[0], ast.Starred):
            parts = [edges[e.id] for e in value.args[0].value.elts if e.id in edges]
            edges[name] = np.unique(np.concatenate(parts), axis=0)
    return Connections(edges)


def load_connections(path: Path) -> Connections:
    return parse_connections(Path(path).read_text())


def _candidate_triangles(edges: np.ndarray, n: int) -> np.ndarray:
    """All 3-cliques of the undirected edge graph, (c, 3) sorted vertex triples."""
    adj = [set() for _ in range(n)]
    for a, b in edges:
        adj[a].add(b)
        adj[b].add(a)
    tris = {tuple(sorted((a, b, c))) for a in range(n) for b in adj[a] if b > a
            for c in adj[a] & adj[b] if c > b}
    return np.asarray(sorted(tris), dtype=np.int32).reshape(-1, 3)


def _drop_separating_cycles(tris: np.ndarray) -> np.ndarray:
    """Remove 3-cycles that are not faces: each of their edges is shared by 3+ candidate triangles
    (the true faces on both sides plus the cycle itself); repeat until every edge has at most two."""
    tris = tris.copy()
    while True:
        edges = np.sort(tris[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 3, 2), axis=2)
        _, inverse, counts = np.unique(edges.reshape(-1, 2), axis=0, return_inverse=True, return_counts=True)
        per_edge = counts[inverse.reshape(-1, 3)]
        bad = (per_edge >= 3).all(axis=1)
        if not bad.any():
            return tris
        tris = tris[~bad]


def triangulate_edges(edges: np.ndarray, points: np.ndarray, n: int = N_LANDMARKS) -> np.ndarray:
    """Triangular faces of a tessellation edge graph, consistently oriented, outward normals +Z-ish.

    edges:  (e, 2) int vertex pairs of a triangle-mesh tessellation
    points: (n, 3) float vertex positions, model frame (+Z towards the viewer); used only to pick
            the outward orientation.
    Faces are the 3-cliques of the graph minus separating 3-cycles (see _drop_separating_cycles).
    Returns (f, 3) int32, counter-clockwise seen from +Z.
    """
    tris = _drop_separating_cycles(_candidate_triangles(edges, n))
    mesh = trimesh.Trimesh(points, tris, process=False)
    trimesh.repair.fix_winding(mesh)
    faces = np.asarray(mesh.faces, dtype=np.int32)
    normals = np.cross(points[faces[:, 1]] - points[faces[:, 0]], points[faces[:, 2]] - points[faces[:, 0]])
    if normals[:, 2].sum() < 0:
        faces = faces[:, ::-1].copy()
    return faces

