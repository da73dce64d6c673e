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
  | 'limit' | 'model_fault';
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
  [extra: string]: unknown;
}
export interface CompleteRequest extends RequestCommon { clip_a: Clip; clip_b: Clip; gap: number; }
export interface ComposeRequest extends RequestCommon { clips: Clip[]; gaps: number | number[]; place?: 'align' | 'translate' | 'none'; }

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
}
export interface ImuChunk {
  type: 'imu'; handle: number; sample: number; sensor: number; name: string; first: number;
  count: number; channels: number; rate: number;
  /** count x channels float32: accelerometer xyz (m/s^2), gyroscope xyz (rad/s)[, magnetometer xyz (uT)] */
  data: Float32Array;
}
export type Chunk = FramesChunk | ImuChunk;

export interface Timing {
  /** performance.now() when the request was written to the socket (null while waiting to connect) */
  sentAt: number | null;
  /** milliseconds from sentAt to `accepted`, to the first frames chunk decoded, to `done` */
  acceptedMs: number | null;
  firstFrameMs: number | null;
  doneMs: number | null;
}

export interface Collected {
  done: Done; rate: number; frames: number; layout: number[];
  /** per sample: frames x 51 positions (frames x 17 x 3) */
  samples: Float32Array[];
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
}

export declare class MdcClient {
  constructor(url: string, opts?: MdcClientOptions);
  readonly url: string;
  readonly hello: Hello | null;
  readonly connected: boolean;
  connect(): Promise<Hello>;
  complete(req: CompleteRequest, opts?: { buffer?: boolean }): MdcStream;
  compose(req: ComposeRequest, opts?: { buffer?: boolean }): MdcStream;
  status(id?: string): Promise<StatusReply>;
  close(): void;
  on(ev: 'open', fn: (h: Hello) => void): this;
  on(ev: 'close', fn: (e: { code: number; reason: string; byUser: boolean }) => void): this;
  on(ev: 'retry', fn: (r: { attempt: number; delayMs: number; error: MdcError }) => void): this;
  on(ev: 'stray', fn: (e: MdcError) => void): this;
  off(ev: string, fn: (...a: any[]) => void): this;
}

export interface BinaryChunk {
  type: 'frames' | 'imu'; handle: number; sample: number; sensor: number; first: number;
  count: number; dim1: number; dim2: number; rate: number; data: Float32Array;
}
export declare const HEADER_BYTES: 32;
export declare const KIND_FRAMES: 1;
export declare const KIND_IMU: 2;
/** Decodes one binary message; throws MdcError (bad_binary, unsupported_version, out_of_range, not_finite). */
export declare function decodeBinary(msg: ArrayBuffer | ArrayBufferView): BinaryChunk;
export declare function encodeBinary(m: Omit<BinaryChunk, 'sensor'> & { sensor?: number; data: ArrayLike<number> }): ArrayBuffer;
