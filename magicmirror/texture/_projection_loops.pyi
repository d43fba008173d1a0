import numpy as np

def view_texels(points: np.ndarray, normals: np.ndarray, R: np.ndarray, t: np.ndarray, focal: np.ndarray,
                principal: np.ndarray, centre: np.ndarray, w: int, h: int, zbuf: np.ndarray, scale: float,
                edges: np.ndarray, depth_tolerance: float, support: np.ndarray,
                min_cosine: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...
