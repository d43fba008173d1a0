"""The blendshape vocabulary: Apple ARKit's 52 names, written with _L/_R suffixes (subject's left/right).

browInnerUp is split into browInnerUp_L/_R as ICT-FaceKit does, so the vocabulary has 53 names.
`to_apple(name)` gives Apple's spelling (eyeBlinkLeft, browInnerUp) for apps that want it.
"""

NAMES: tuple[str, ...] = (
    "browDown_L", "browDown_R", "browInnerUp_L", "browInnerUp_R", "browOuterUp_L", "browOuterUp_R",
    "cheekPuff_L", "cheekPuff_R", "cheekSquint_L", "cheekSquint_R",
    "eyeBlink_L", "eyeBlink_R", "eyeLookDown_L", "eyeLookDown_R", "eyeLookIn_L", "eyeLookIn_R",
    "eyeLookOut_L", "eyeLookOut_R", "eyeLookUp_L", "eyeLookUp_R", "eyeSquint_L", "eyeSquint_R",
    "eyeWide_L", "eyeWide_R",
    "jawForward", "jawLeft", "jawOpen", "jawRight",
    "mouthClose", "mouthDimple_L", "mouthDimple_R", "mouthFrown_L", "mouthFrown_R", "mouthFunnel",
    "mouthLeft", "mouthLowerDown_L", "mouthLowerDown_R", "mouthPress_L", "mouthPress_R", "mouthPucker",
    "mouthRight", "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper",
    "mouthSmile_L", "mouthSmile_R", "mouthStretch_L", "mouthStretch_R", "mouthUpperUp_L", "mouthUpperUp_R",
    "noseSneer_L", "noseSneer_R",
)


def to_apple(name: str) -> str:
    """'eyeBlink_L' -> 'eyeBlinkLeft'; 'browInnerUp_L' -> 'browInnerUp' (Apple has one)."""
    if name.startswith("browInnerUp"):
        return "browInnerUp"
    if name.endswith("_L"):
        return name[:-2] + "Left"
    if name.endswith("_R"):
        return name[:-2] + "Right"
    return name


def mirror(name: str) -> str:
    """The name of the same shape on the other side ('eyeBlink_L' <-> 'eyeBlink_R'; 'jawLeft' <-> 'jawRight')."""
    swaps = {"_L": "_R", "_R": "_L"}
    if name[-2:] in swaps:
        return name[:-2] + swaps[name[-2:]]
    for a, b in (("Left", "Right"), ("Right", "Left")):
        if name.endswith(a):
            return name[: -len(a)] + b
    return name
