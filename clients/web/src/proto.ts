// The live wire format, parsed at start-up from the same proto/ file the services compile.
import protobuf from "protobufjs";
import liveProto from "@proto/magicmirror/v1/live.proto?raw";

const root = protobuf.parse(liveProto, { keepCase: true }).root;
export const ClientMessage = root.lookupType("magicmirror.v1.ClientMessage");
export const ServerMessage = root.lookupType("magicmirror.v1.ServerMessage");
export const Mode = { UNSPECIFIED: 0, REGULAR: 1, CARICATURE: 2 } as const;
export const VertexEncoding = { FLOAT32: 1, FLOAT16: 2 } as const;

export interface LiveResult {
  seq: number;
  lost: boolean;
  rotation: number[];
  translation: number[];
  weights: number[];
  vertices: Uint8Array;
  vertex_encoding: number;
  timings?: { total_ms?: number; track_ms?: number; translate_ms?: number };
  dropped: number | { toNumber(): number };
  capture_ts_ms: number | { toNumber(): number };
  mode: number;
}

export interface ServerEnvelope {
  start?: { session_id: string; blendshape_names: string[]; n_vertices: number; vertex_encoding: number };
  result?: LiveResult;
  end?: { reason: string };
  error?: { code: number; message: string; fatal: boolean; seq: number };
}

export function encodeFrame(seq: number, captureTs: number, image: Uint8Array, width: number, height: number) {
  return ClientMessage.encode(
    ClientMessage.create({ frame: { seq, capture_ts_ms: captureTs, image, width, height } }),
  ).finish();
}

/** A live control; calibrate: the driver holds a neutral face (the service refits it over the next
 * second); shapeStyle "" keeps the session's caricature shape style. */
export function encodeControl(strength: number, mode: number, calibrate = false, shapeStyle = "") {
  return ClientMessage.encode(
    ClientMessage.create({ control: { strength, mode, calibrate, shape_style: shapeStyle } }),
  ).finish();
}

export function decodeServer(data: ArrayBuffer): ServerEnvelope {
  return ServerMessage.decode(new Uint8Array(data)) as unknown as ServerEnvelope;
}

export function toNumber(v: number | { toNumber(): number } | undefined): number {
  if (v === undefined || v === null) return 0;
  return typeof v === "number" ? v : v.toNumber();
}

/** Vertex bytes -> Float32Array (n*3), for either encoding. */
export function decodeVertices(bytes: Uint8Array, encoding: number): Float32Array {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (encoding === VertexEncoding.FLOAT16) {
    const out = new Float32Array(bytes.byteLength / 2);
    for (let i = 0; i < out.length; i++) out[i] = halfToFloat(view.getUint16(i * 2, true));
    return out;
  }
  const out = new Float32Array(bytes.byteLength / 4);
  for (let i = 0; i < out.length; i++) out[i] = view.getFloat32(i * 4, true);
  return out;
}

export function halfToFloat(h: number): number {
  const s = h & 0x8000 ? -1 : 1;
  const e = (h >> 10) & 0x1f;
  const f = h & 0x3ff;
  if (e === 0) return s * 2 ** -14 * (f / 1024);
  if (e === 31) return f ? NaN : s * Infinity;
  return s * 2 ** (e - 15) * (1 + f / 1024);
}
