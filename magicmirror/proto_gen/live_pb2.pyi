from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class Mode(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    MODE_UNSPECIFIED: _ClassVar[Mode]
    MODE_REGULAR: _ClassVar[Mode]
    MODE_CARICATURE: _ClassVar[Mode]

class VertexEncoding(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    VERTEX_ENCODING_UNSPECIFIED: _ClassVar[VertexEncoding]
    VERTEX_FLOAT32: _ClassVar[VertexEncoding]
    VERTEX_FLOAT16: _ClassVar[VertexEncoding]
MODE_UNSPECIFIED: Mode
MODE_REGULAR: Mode
MODE_CARICATURE: Mode
VERTEX_ENCODING_UNSPECIFIED: VertexEncoding
VERTEX_FLOAT32: VertexEncoding
VERTEX_FLOAT16: VertexEncoding

class LiveFrame(_message.Message):
    __slots__ = ("session_id", "seq", "capture_ts_ms", "image", "width", "height", "frame_width", "frame_height")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SEQ_FIELD_NUMBER: _ClassVar[int]
    CAPTURE_TS_MS_FIELD_NUMBER: _ClassVar[int]
    IMAGE_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    FRAME_WIDTH_FIELD_NUMBER: _ClassVar[int]
    FRAME_HEIGHT_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    seq: int
    capture_ts_ms: int
    image: bytes
    width: int
    height: int
    frame_width: int
    frame_height: int
    def __init__(self, session_id: _Optional[str] = ..., seq: _Optional[int] = ..., capture_ts_ms: _Optional[int] = ..., image: _Optional[bytes] = ..., width: _Optional[int] = ..., height: _Optional[int] = ..., frame_width: _Optional[int] = ..., frame_height: _Optional[int] = ...) -> None: ...

class LiveControl(_message.Message):
    __slots__ = ("strength", "mode", "calibrate", "shape_style")
    STRENGTH_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    CALIBRATE_FIELD_NUMBER: _ClassVar[int]
    SHAPE_STYLE_FIELD_NUMBER: _ClassVar[int]
    strength: float
    mode: Mode
    calibrate: bool
    shape_style: str
    def __init__(self, strength: _Optional[float] = ..., mode: _Optional[_Union[Mode, str]] = ..., calibrate: _Optional[bool] = ..., shape_style: _Optional[str] = ...) -> None: ...

class ClientMessage(_message.Message):
    __slots__ = ("frame", "control")
    FRAME_FIELD_NUMBER: _ClassVar[int]
    CONTROL_FIELD_NUMBER: _ClassVar[int]
    frame: LiveFrame
    control: LiveControl
    def __init__(self, frame: _Optional[_Union[LiveFrame, _Mapping]] = ..., control: _Optional[_Union[LiveControl, _Mapping]] = ...) -> None: ...

class Timings(_message.Message):
    __slots__ = ("decode_ms", "track_ms", "translate_ms", "total_ms", "queue_ms", "landmarks_ms")
    DECODE_MS_FIELD_NUMBER: _ClassVar[int]
    TRACK_MS_FIELD_NUMBER: _ClassVar[int]
    TRANSLATE_MS_FIELD_NUMBER: _ClassVar[int]
    TOTAL_MS_FIELD_NUMBER: _ClassVar[int]
    QUEUE_MS_FIELD_NUMBER: _ClassVar[int]
    LANDMARKS_MS_FIELD_NUMBER: _ClassVar[int]
    decode_ms: float
    track_ms: float
    translate_ms: float
    total_ms: float
    queue_ms: float
    landmarks_ms: float
    def __init__(self, decode_ms: _Optional[float] = ..., track_ms: _Optional[float] = ..., translate_ms: _Optional[float] = ..., total_ms: _Optional[float] = ..., queue_ms: _Optional[float] = ..., landmarks_ms: _Optional[float] = ...) -> None: ...

class LiveResult(_message.Message):
    __slots__ = ("seq", "lost", "rotation", "translation", "weights", "vertices", "vertex_encoding", "timings", "dropped", "capture_ts_ms", "mode", "strength", "shape_style", "max_downscale")
    SEQ_FIELD_NUMBER: _ClassVar[int]
    LOST_FIELD_NUMBER: _ClassVar[int]
    ROTATION_FIELD_NUMBER: _ClassVar[int]
    TRANSLATION_FIELD_NUMBER: _ClassVar[int]
    WEIGHTS_FIELD_NUMBER: _ClassVar[int]
    VERTICES_FIELD_NUMBER: _ClassVar[int]
    VERTEX_ENCODING_FIELD_NUMBER: _ClassVar[int]
    TIMINGS_FIELD_NUMBER: _ClassVar[int]
    DROPPED_FIELD_NUMBER: _ClassVar[int]
    CAPTURE_TS_MS_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    STRENGTH_FIELD_NUMBER: _ClassVar[int]
    SHAPE_STYLE_FIELD_NUMBER: _ClassVar[int]
    MAX_DOWNSCALE_FIELD_NUMBER: _ClassVar[int]
    seq: int
    lost: bool
    rotation: _containers.RepeatedScalarFieldContainer[float]
    translation: _containers.RepeatedScalarFieldContainer[float]
    weights: _containers.RepeatedScalarFieldContainer[float]
    vertices: bytes
    vertex_encoding: VertexEncoding
    timings: Timings
    dropped: int
    capture_ts_ms: int
    mode: Mode
    strength: float
    shape_style: str
    max_downscale: float
    def __init__(self, seq: _Optional[int] = ..., lost: _Optional[bool] = ..., rotation: _Optional[_Iterable[float]] = ..., translation: _Optional[_Iterable[float]] = ..., weights: _Optional[_Iterable[float]] = ..., vertices: _Optional[bytes] = ..., vertex_encoding: _Optional[_Union[VertexEncoding, str]] = ..., timings: _Optional[_Union[Timings, _Mapping]] = ..., dropped: _Optional[int] = ..., capture_ts_ms: _Optional[int] = ..., mode: _Optional[_Union[Mode, str]] = ..., strength: _Optional[float] = ..., shape_style: _Optional[str] = ..., max_downscale: _Optional[float] = ...) -> None: ...

class SessionStart(_message.Message):
    __slots__ = ("session_id", "avatar_id", "blendshape_names", "n_vertices", "vertex_encoding", "max_message_bytes", "max_width", "max_height")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    AVATAR_ID_FIELD_NUMBER: _ClassVar[int]
    BLENDSHAPE_NAMES_FIELD_NUMBER: _ClassVar[int]
    N_VERTICES_FIELD_NUMBER: _ClassVar[int]
    VERTEX_ENCODING_FIELD_NUMBER: _ClassVar[int]
    MAX_MESSAGE_BYTES_FIELD_NUMBER: _ClassVar[int]
    MAX_WIDTH_FIELD_NUMBER: _ClassVar[int]
    MAX_HEIGHT_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    avatar_id: str
    blendshape_names: _containers.RepeatedScalarFieldContainer[str]
    n_vertices: int
    vertex_encoding: VertexEncoding
    max_message_bytes: int
    max_width: int
    max_height: int
    def __init__(self, session_id: _Optional[str] = ..., avatar_id: _Optional[str] = ..., blendshape_names: _Optional[_Iterable[str]] = ..., n_vertices: _Optional[int] = ..., vertex_encoding: _Optional[_Union[VertexEncoding, str]] = ..., max_message_bytes: _Optional[int] = ..., max_width: _Optional[int] = ..., max_height: _Optional[int] = ...) -> None: ...

class SessionEnd(_message.Message):
    __slots__ = ("reason", "frames_received", "results_sent", "dropped")
    REASON_FIELD_NUMBER: _ClassVar[int]
    FRAMES_RECEIVED_FIELD_NUMBER: _ClassVar[int]
    RESULTS_SENT_FIELD_NUMBER: _ClassVar[int]
    DROPPED_FIELD_NUMBER: _ClassVar[int]
    reason: str
    frames_received: int
    results_sent: int
    dropped: int
    def __init__(self, reason: _Optional[str] = ..., frames_received: _Optional[int] = ..., results_sent: _Optional[int] = ..., dropped: _Optional[int] = ...) -> None: ...

class Error(_message.Message):
    __slots__ = ("code", "message", "seq", "fatal")
    class Code(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        CODE_UNSPECIFIED: _ClassVar[Error.Code]
        BAD_MESSAGE: _ClassVar[Error.Code]
        TOO_LARGE: _ClassVar[Error.Code]
        BAD_IMAGE: _ClassVar[Error.Code]
        AVATAR_NOT_READY: _ClassVar[Error.Code]
        NO_SERVICE: _ClassVar[Error.Code]
        INTERNAL: _ClassVar[Error.Code]
        TOO_MANY_SESSIONS: _ClassVar[Error.Code]
    CODE_UNSPECIFIED: Error.Code
    BAD_MESSAGE: Error.Code
    TOO_LARGE: Error.Code
    BAD_IMAGE: Error.Code
    AVATAR_NOT_READY: Error.Code
    NO_SERVICE: Error.Code
    INTERNAL: Error.Code
    TOO_MANY_SESSIONS: Error.Code
    CODE_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    SEQ_FIELD_NUMBER: _ClassVar[int]
    FATAL_FIELD_NUMBER: _ClassVar[int]
    code: Error.Code
    message: str
    seq: int
    fatal: bool
    def __init__(self, code: _Optional[_Union[Error.Code, str]] = ..., message: _Optional[str] = ..., seq: _Optional[int] = ..., fatal: _Optional[bool] = ...) -> None: ...

class ServerMessage(_message.Message):
    __slots__ = ("start", "result", "end", "error")
    START_FIELD_NUMBER: _ClassVar[int]
    RESULT_FIELD_NUMBER: _ClassVar[int]
    END_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    start: SessionStart
    result: LiveResult
    end: SessionEnd
    error: Error
    def __init__(self, start: _Optional[_Union[SessionStart, _Mapping]] = ..., result: _Optional[_Union[LiveResult, _Mapping]] = ..., end: _Optional[_Union[SessionEnd, _Mapping]] = ..., error: _Optional[_Union[Error, _Mapping]] = ...) -> None: ...

class BusInput(_message.Message):
    __slots__ = ("index", "received_ts_ms", "message")
    INDEX_FIELD_NUMBER: _ClassVar[int]
    RECEIVED_TS_MS_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    index: int
    received_ts_ms: float
    message: ClientMessage
    def __init__(self, index: _Optional[int] = ..., received_ts_ms: _Optional[float] = ..., message: _Optional[_Union[ClientMessage, _Mapping]] = ...) -> None: ...

class BusTracked(_message.Message):
    __slots__ = ("result", "received_ts_ms", "mode", "strength", "shape_style")
    RESULT_FIELD_NUMBER: _ClassVar[int]
    RECEIVED_TS_MS_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    STRENGTH_FIELD_NUMBER: _ClassVar[int]
    SHAPE_STYLE_FIELD_NUMBER: _ClassVar[int]
    result: LiveResult
    received_ts_ms: float
    mode: Mode
    strength: float
    shape_style: str
    def __init__(self, result: _Optional[_Union[LiveResult, _Mapping]] = ..., received_ts_ms: _Optional[float] = ..., mode: _Optional[_Union[Mode, str]] = ..., strength: _Optional[float] = ..., shape_style: _Optional[str] = ...) -> None: ...
