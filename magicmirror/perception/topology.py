"""Facts about MediaPipe's 468-point face-mesh topology, measured here rather than copied (except
the iris model's point map, EYE_POINTS_*, which is MediaPipe's).

MESH_MIRROR[i] is the point that i becomes when the face is mirrored left-right (an involution; 28
midline points map to themselves). Measured by running the landmark model on 35 crops (astronaut,
300-W, 300-VW, 300W-LP, AFLW2000-3D) and on their horizontal flips, summing the distance of every
point to every un-flipped point, and solving the assignment on the symmetrised cost
(scipy.optimize.linear_sum_assignment). It agrees with the known pairs 33/263, 133/362, 61/291.
"""

import numpy as np

# MediaPipe's FACEMESH_FACE_OVAL as a closed loop of landmark indices (forehead top, clockwise in
# the image). The silhouette: these points slide over the surface as the head turns.
FACE_OVAL: tuple[int, ...] = (10, 338, 297, 332, 284, 251, 389, 356, 454, 323, 361, 288, 397, 365, 379,
                              378, 400, 377, 152, 148, 176, 149, 150, 136, 172, 58, 132, 93, 234, 127,
                              162, 21, 54, 103, 67, 109)

MESH_MIRROR = np.array([
    0, 1, 2, 248, 4, 5, 6, 249, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 250, 251, 252,
    253, 254, 255, 256, 257, 258, 259, 260, 261, 262, 263, 264, 265, 266, 267, 268, 269, 270,
    271, 272, 273, 274, 275, 276, 277, 278, 279, 280, 281, 282, 283, 284, 285, 286, 287, 288,
    289, 290, 291, 292, 293, 294, 295, 296, 297, 298, 299, 300, 301, 302, 303, 304, 305, 306,
    307, 308, 309, 310, 311, 312, 313, 314, 315, 316, 317, 318, 319, 320, 321, 322, 323, 94,
    324, 325, 326, 327, 328, 329, 330, 331, 332, 333, 334, 335, 336, 337, 338, 339, 340, 341,
    342, 343, 344, 345, 346, 347, 348, 349, 350, 351, 352, 353, 354, 355, 356, 357, 358, 359,
    360, 361, 362, 363, 364, 365, 366, 367, 368, 369, 370, 371, 372, 373, 374, 375, 376, 377,
    378, 379, 151, 152, 380, 381, 382, 383, 384, 385, 386, 387, 388, 389, 390, 164, 391, 392,
    393, 168, 394, 395, 396, 397, 398, 399, 175, 400, 401, 402, 403, 404, 405, 406, 407, 408,
    409, 410, 411, 412, 413, 414, 415, 416, 417, 418, 195, 419, 197, 420, 199, 200, 421, 422,
    423, 424, 425, 426, 427, 428, 429, 430, 431, 432, 433, 434, 435, 436, 437, 438, 439, 440,
    441, 442, 443, 444, 445, 446, 447, 448, 449, 450, 451, 452, 453, 454, 455, 456, 457, 458,
    459, 460, 461, 462, 463, 464, 465, 466, 467, 3, 7, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29,
    30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49, 50, 51, 52,
    53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 68, 69, 70, 71, 72, 73, 74, 75,
    76, 77, 78, 79, 80, 81, 82, 83, 84, 85, 86, 87, 88, 89, 90, 91, 92, 93, 95, 96, 97, 98, 99,
    100, 101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116, 117,
    118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133, 134, 135,
    136, 137, 138, 139, 140, 141, 142, 143, 144, 145, 146, 147, 148, 149, 150, 153, 154, 155,
    156, 157, 158, 159, 160, 161, 162, 163, 165, 166, 167, 169, 170, 171, 172, 173, 174, 176,
    177, 178, 179, 180, 181, 182, 183, 184, 185, 186, 187, 188, 189, 190, 191, 192, 193, 194,
    196, 198, 201, 202, 203, 204, 205, 206, 207, 208, 209, 210, 211, 212, 213, 214, 215, 216,
    217, 218, 219, 220, 221, 222, 223, 224, 225, 226, 227, 228, 229, 230, 231, 232, 233, 234,
    235, 236, 237, 238, 239, 240, 241, 242, 243, 244, 245, 246, 247
], dtype=np.intp)
MESH_MIRROR.setflags(write=False)

# Mesh index of each of the iris model's 71 points (MediaPipe's iris_landmark landmarks-refinement
# map, Apache-2.0): lower lid corner to corner (9), upper lid without corners (7), then the halos
# around the eye and the brow. Index 0 of a side is its outer corner, in the mesh's "right" (the
# subject's right, 33 -> 133) and "left" (263 -> 362) orders; the left eye's crop is mirrored.
EYE_POINTS_R = (
    33, 7, 163, 144, 145, 153, 154, 155, 133, 246, 161, 160, 159, 158, 157, 173,
    130, 25, 110, 24, 23, 22, 26, 112, 243, 247, 30, 29, 27, 28, 56, 190,
    226, 31, 228, 229, 230, 231, 232, 233, 244, 113, 225, 224, 223, 222, 221, 189,
    35, 124, 46, 53, 52, 65, 143, 111, 117, 118, 119, 120, 121, 128, 245,
    156, 70, 63, 105, 66, 107, 55, 193)
EYE_POINTS_L = tuple(int(i) for i in MESH_MIRROR[list(EYE_POINTS_R)])  # the mirror image, same order
EYELID_COUNT = 16  # the first 16 points of a side: the lid margins, corners included
EYELIDS_R, EYELIDS_L = EYE_POINTS_R[:EYELID_COUNT], EYE_POINTS_L[:EYELID_COUNT]
# the next two rings around each eye (the skin between lid margin and socket rim)
EYE_HALOS_R, EYE_HALOS_L = EYE_POINTS_R[EYELID_COUNT:48], EYE_POINTS_L[EYELID_COUNT:48]
