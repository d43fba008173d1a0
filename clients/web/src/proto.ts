// The live wire format: the message classes generated from proto/ by protoc-gen-es (src/gen,
// `npm run gen`), with the few helpers the page needs around them.
import { create, fromBinary, toBinary } from "@bufbuild/protobuf";
import {
  ClientMessageSchema, Mode, ServerMessageSchema, VertexEncoding, type LiveResult, type ServerMessage,
} from "./gen/magicmirror/v1/live_pb";

export { Mode, VertexEncoding, type LiveResult };
export type ServerEnvelope = ServerMessage["msg"];

/** width x height: the image's size; frameWidth x frameHeight: the camera frame it was reduced
 * from (LiveResult.maxDownscale), 0 when the image is the whole frame at full size. */
export function encodeFrame(seq: number, captureTs: number, image: Uint8Array, width: number, height: number,
                            frameWidth = 0, frameHeight = 0) {
  return toBinary(ClientMessageSchema, create(ClientMessageSchema, {
    msg: { case: "frame", value: { seq, captureTsMs: BigInt(Math.round(captureTs)), image, width, height,
                                   frameWidth, frameHeight } },
  }));
}

/** The image size to send a fw x fh camera frame at, reduced by the last result's maxDownscale
 * (0 or 1: full size). */
export function downscaledSize(fw: number, fh: number, maxDownscale: number): [number, number] {
  const f = maxDownscale > 1 ? maxDownscale : 1;
  return [Math.max(1, Math.round(fw / f)), Math.max(1, Math.round(fh / f))];
}

/** Strength and mode apply from the next frame; calibrate: the driver holds a neutral face (the
 * service refits it over the next second); shapeStyle "" keeps the session's caricature shape style. */
export function encodeControl(strength: number, mode: Mode, calibrate = false, shapeStyle = "") {
  return toBinary(ClientMessageSchema, create(ClientMessageSchema, {
    msg: { case: "control", value: { strength, mode, calibrate, shapeStyle } },
  }));
}

export function decodeServer(data: ArrayBuffer | Uint8Array): ServerEnvelope {
  return fromBinary(ServerMessageSchema, data instanceof Uint8Array ? data : new Uint8Array(data)).msg;
}

export function toNumber(v: number | bigint | undefined): number {
  return v === undefined ? 0 : Number(v);
}

/** Vertex bytes -> Float32Array (n*3), for either encoding. */
export function decodeVertices(bytes: Uint8Array, encoding: number): Float32Array {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (encoding === VertexEncoding.VERTEX_FLOAT16) {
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
