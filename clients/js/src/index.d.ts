// Type declarations of mdcd-client (hand-written; the protocol is proto/PROTOCOL.md).

export declare const SUBPROTOCOL: 'mdc.v1';
export declare const PROTOCOL_VERSION: 1;
/** The protocol minor this library speaks (sent in its hello). */
export declare const CLIENT_MINOR: number;
export declare const JOINTS: readonly string[];
export declare const PARENTS: readonly number[];

export type ProtocolErrorCode =
  | 'bad_json' | 'bad_type' | 'bad_field' | 'missing_field' | 'out_of_range' | 'not_finite'
  | 'too_large' | 'unknown_type' | 'unsupported_version' | 'unsupported' | 'busy' | 'cancelled'
  | 'deadline' | 'shutting_down' | 'unknown_id' | 'duplicate_id' | 'internal' | 'bad_binary'
  | 'limit' | 'model_fault' | 'bad_rig' | 'rig_conflict' | 'no_rig';
export type TransportErrorCode = 'unreachable' | 'connection_closed' | 'timeout' | 'bad_reply' | 'bad_request';
export declare const ERROR_CODES: readonly ProtocolErrorCode[];
export declare const TRANSPORT_CODES: readonly TransportErrorCode[];

export declare class MdcError extends Error {
  constructor(code: string, message: string, extra?: { id?: string | null; path?: string; cause?: unknown });
  /** A protocol code (from the server) or a transport code (from this library). */
  readonly code: ProtocolErrorCode | TransportErrorCode | (string & {});
  /** The request the error is about, when known. */
  readonly id: string | null;
  /** The JSON path of the offending value, e.g. "complete.gap". */
  readonly path?: string;
  /** false for a code this library does not know (a newer server): treat it like `internal`. */
  readonly known: boolean;
  /** true for busy, shutting_down and the transport failures. */
  readonly retryable: boolean;
  static fromServer(m: { id?: string | null; code: string; message?: string; path?: string }): MdcError;
}
export declare class MdcConnectionError extends MdcError {
  /** The HTTP status of a refused handshake (Node's `ws` reports it; browsers do not). */
  readonly status?: number;
}

/** [x, y, z] in metres, +Y up. */
export type Vec3 = [number, number, number];
export interface Clip {
  /** frames x 17 joints x [x, y, z] (Human3.6M order, JOINTS) */
  frames: Vec3[][];
  rate?: number;
  units?: 'm' | 'cm' | 'mm';
  first?: number;
  count?: number;
  [extra: string]: unknown;
}
export interface Sensor {
  joint: string; name?: string; preset?: string; rate?: number; mag?: boolean;
  seed?: number | string; offset?: Vec3; rotation?: [number, number, number, number];
  segment?: string; free_accel?: boolean; temperature?: number; acc_range_g?: number;
  gyro_range_dps?: number;
}
interface RequestCommon {
  id?: string; samples?: number; steps?: number; eta?: number; seed?: number | string;
  sampler?: 'ddim' | 'ddpm'; padding?: 'zero' | 'repeat' | 'last' | 'both' | 'linear';
  context_a?: number; context_b?: number; deadline_ms?: number;
  encoding?: 'json' | 'binary'; chunk?: number; imu?: Sensor[];
  /** minor 3 */
  output?: 'rotations' | 'positions' | 'both'; contacts?: boolean;
  [extra: string]: unknown;
}
/** A clip on the declared rig (minor 3): one [w, x, y, z] per rig joint per frame, and the root joint's local position. */
export interface RotationClip {
  rotations: [number, number, number, number][][];
  root: Vec3[];
  rate?: number; first?: number; count?: number;
}
export interface CompleteRequest extends RequestCommon { clip_a: Clip | RotationClip; clip_b: Clip | RotationClip; gap: number; }
export interface ComposeRequest extends RequestCommon { clips: (Clip | RotationClip)[]; gaps: number | number[]; place?: 'align' | 'translate' | 'none'; }

export interface Hello {
  type: 'hello'; server: string; version: number; minor: number; rate: number;
  model: { name: string; his: number; fut: number; window: number; features: number; params: number; [k: string]: unknown };
  limits: Record<string, number>; imu_presets?: string[];
  [k: string]: unknown;
}
export interface Accepted { type: 'accepted'; id: string; handle: number; position: number; seed: number | string; frames: number; rate: number; }
export interface Progress { type: 'progress'; id: string; step: number; total: number; }
export interface Done {
  type: 'done'; id: string; handle: number; samples: number; frames: number; rate: number; layout: number[];
  timings: { queue_ms: number; first_frame_ms: number; compute_ms: number; total_ms: number };
  quality: { seams: { pos: number; vel: number; acc: number }[][] };
  counts: { steps: number; frames: number; imu: number; batch_mean: number };
  [k: string]: unknown;
}
export interface StatusReply {
  type: 'status'; queue_depth: number; queue_size: number; active: number; workers: number;
  connections: number; draining: boolean;
  requests: { id: string; handle: number; state: 'queued' | 'running' | 'streaming'; position: number; step: number; total: number; age_ms: number }[];
}

/** A chunk of output frames: data holds count frames, frame-major. */
export interface FramesChunk {
  type: 'frames'; handle: number; sample: number; first: number; count: number; rate: number;
  /** count x 17 x 3 float32 positions in metres */
  data: Float32Array;
  contacts: Uint8Array | null;
}
export interface ImuChunk {
  type: 'imu'; handle: number; sample: number; sensor: number; name: string; first: number;
  count: number; channels: number; rate: number;
  /** count x channels float32: accelerometer xyz (m/s^2), gyroscope xyz (rad/s)[, magnetometer xyz (uT)] */
  data: Float32Array;
}
/** Rotation frames on the declared rig (minor 3): per frame root x, y, z then J quaternions w, x, y, z. */
export interface RotationsChunk {
  type: 'rotations'; handle: number; sample: number; first: number; count: number; rate: number;
  /** J, the rig's joint count, and stride = 3 + 4 J floats per frame */
  joints: number; stride: number;
  data: Float32Array;
  /** per frame: bit 0 left foot planted, bit 1 right (when the request asked for contacts) */
  contacts: Uint8Array | null;
}
export type Chunk = FramesChunk | ImuChunk | RotationsChunk;

export interface Timing {
  /** performance.now() when the request was written to the socket (null while waiting to connect) */
  sentAt: number | null;
  /** milliseconds from sentAt to `accepted`, to the first frames chunk decoded, to `done` */
  acceptedMs: number | null;
  /** the first frames of either kind; the first rotation frames; the first position frames */
  firstFrameMs: number | null;
  firstRotationMs: number | null;
  firstPositionMs: number | null;
  doneMs: number | null;
}

export interface Collected {
  done: Done; rate: number; frames: number; layout: number[];
  /** per sample: frames x 51 positions (frames x 17 x 3) */
  samples: Float32Array[];
  /** per sample: frames x stride (root + J quaternions), when the request asked for rotations */
  rotations: Float32Array[];
  stride: number | null;
  /** per sample, per frame: contact bits */
  contacts: Uint8Array[];
  imu: { sample: number; sensor: number; name: string; channels: number; rate: number; rows: number; data: Float32Array }[];
}

/** One request: an async iterable of its chunks, events, cancel, timing. */
export declare class MdcStream implements AsyncIterable<Chunk> {
  readonly id: string;
  readonly type: 'complete' | 'compose';
  readonly handle: number | null;
  readonly accepted: Accepted | null;
  readonly result: Done | null;
  readonly error: MdcError | null;
  readonly finished: boolean;
  readonly timing: Timing;
  /** Resolves with `done`; rejects with MdcError (code `cancelled` after cancel()). */
  readonly done: Promise<Done>;
  on(ev: 'accepted', fn: (m: Accepted) => void): this;
  on(ev: 'progress', fn: (m: Progress) => void): this;
  on(ev: 'frames', fn: (c: FramesChunk) => void): this;
  on(ev: 'rotations', fn: (c: RotationsChunk) => void): this;
  on(ev: 'imu', fn: (c: ImuChunk) => void): this;
  on(ev: 'done', fn: (m: Done) => void): this;
  on(ev: 'error', fn: (e: MdcError) => void): this;
  off(ev: string, fn: (...a: any[]) => void): this;
  cancel(): void;
  collect(): Promise<Collected>;
  /** Leaving a for-await loop early cancels the request. */
  [Symbol.asyncIterator](): AsyncIterator<Chunk>;
}

export interface MdcClientOptions {
  /** The WebSocket constructor: globalThis.WebSocket in browsers; in Node 20 `ws`'s default export. */
  WebSocket?: any;
  /** Subprotocol list; default ['mdc.v1']. */
  protocols?: string[];
  /** Third argument of the constructor (Node's `ws`: { headers: { Authorization: 'Bearer ...' } }). */
  wsOptions?: unknown;
  /** Connection attempts after the first (default 3), delay before the first retry (200 ms, doubling up to maxRetryDelayMs 3000). */
  retries?: number; retryDelayMs?: number; maxRetryDelayMs?: number;
  /** No hello within this: the attempt fails with `timeout` (default 5000 ms). */
  helloTimeoutMs?: number;
  /** Idle time before a status probe (default 20000 ms; 0 = off), and how long to wait for any reply (10000 ms). */
  keepaliveMs?: number; keepaliveTimeoutMs?: number;
  /** Sent in hello.client (default "mdc-js/0.1"). */
  client?: string;
  /** Bearer token, sent as a second subprotocol value (browsers cannot set Authorization; minor 3). */
  token?: string;
}

export interface RigJoint { name: string; parent: number; offset: Vec3; order?: 'XYZ' | 'XZY' | 'YXZ' | 'YZX' | 'ZXY' | 'ZYX'; }
export interface RigDeclaration {
  joints?: RigJoint[]; bvh?: string; root_joint?: string; units?: 'm' | 'cm' | 'mm' | 'in';
  pose?: { rotations: [number, number, number, number][]; root: Vec3 };
}
export interface RigReply {
  type: 'rig'; joints: string[]; parents: number[]; root_joint: string; scale: number;
  units: string; up: string; facing: string; family: string;
  mapping: { joint: string; rule: string; from: string[]; why: string }[];
  unmapped: string[];
}
/** "base64url.bearer.mdcd.<token>" */
export declare function tokenProtocol(token: string): string;

export declare class MdcClient {
  constructor(url: string, opts?: MdcClientOptions);
  readonly url: string;
  readonly hello: Hello | null;
  readonly connected: boolean;
  connect(): Promise<Hello>;
  complete(req: CompleteRequest, opts?: { buffer?: boolean }): MdcStream;
  compose(req: ComposeRequest, opts?: { buffer?: boolean }): MdcStream;
  status(id?: string): Promise<StatusReply>;
  /** Declares the connection's rig (minor 3); declared again by itself after a reconnect. */
  declareRig(rig: RigDeclaration): Promise<RigReply>;
  readonly rig: RigReply | null;
  close(): void;
  on(ev: 'open', fn: (h: Hello) => void): this;
  on(ev: 'close', fn: (e: { code: number; reason: string; byUser: boolean }) => void): this;
  on(ev: 'retry', fn: (r: { attempt: number; delayMs: number; error: MdcError }) => void): this;
  on(ev: 'stray', fn: (e: MdcError) => void): this;
  off(ev: string, fn: (...a: any[]) => void): this;
}

export interface BinaryChunk {
  type: 'frames' | 'imu' | 'rotations';
  contacts: Uint8Array | null; handle: number; sample: number; sensor: number; first: number;
  count: number; dim1: number; dim2: number; rate: number; data: Float32Array;
}
export declare const HEADER_BYTES: 32;
export declare const KIND_FRAMES: 1;
export declare const KIND_IMU: 2;
export declare const KIND_RIG: 3;
export declare const FLAG_NONE: 0xffff;
export declare const FLAG_CONTACTS: 0xfffe;
/** Decodes one binary message; throws MdcError (bad_binary, unsupported_version, out_of_range, not_finite). */
export declare function decodeBinary(msg: ArrayBuffer | ArrayBufferView): BinaryChunk;
export declare function encodeBinary(m: Omit<BinaryChunk, 'sensor' | 'contacts'> & { sensor?: number; data: ArrayLike<number>; contacts?: ArrayLike<number> }): ArrayBuffer;
