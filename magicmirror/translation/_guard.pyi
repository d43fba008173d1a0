import numpy as np

def path_is_clean(x: np.ndarray, y: np.ndarray, s: float, triangles: np.ndarray, edges: np.ndarray,
                  max_ratio_sq: float) -> bool: ...
