// errors.js - the typed errors of the mdc client library.
//
// MdcError carries a `code`: one of the protocol's stable error codes (proto/PROTOCOL.md,
// "Errors"), which the server sends in `error` messages, or one of the library's own
// transport codes (TRANSPORT_CODES below) for failures that never reached the server. An
// unknown code from a newer server is kept as it came but `known` is false, and callers treat
// it like `internal`, as the protocol asks.

/** The protocol's error codes (mdc.v1, minors 0..3), in the order of PROTOCOL.md's table. */
export const ERROR_CODES = Object.freeze([
  'bad_json', 'bad_type', 'bad_field', 'missing_field', 'out_of_range', 'not_finite',
  'too_large', 'unknown_type', 'unsupported_version', 'unsupported', 'busy', 'cancelled',
  'deadline', 'shutting_down', 'unknown_id', 'duplicate_id', 'internal', 'bad_binary', 'limit',
  'model_fault', 'bad_rig', 'rig_conflict', 'no_rig',
]);

/** The library's own codes: the connection could not be made, closed, or timed out. */
export const TRANSPORT_CODES = Object.freeze([
  'unreachable',       // every connection attempt failed (refused, DNS, handshake refused)
  'connection_closed', // the connection closed while the request was in flight
  'timeout',           // no hello, or no keepalive answer, within the configured time
  'bad_reply',         // a server message that is not JSON or not a valid binary chunk
  'bad_request',       // the request object was refused before sending (the message says why)
]);

// Codes a caller may retry on the same or another server without changing the request.
const RETRYABLE = new Set(['busy', 'shutting_down', 'unreachable', 'connection_closed', 'timeout']);

export class MdcError extends Error {
  /**
   * @param {string} code a protocol or transport code
   * @param {string} message for people (the server's message when it came from the server)
   * @param {{id?: string|null, path?: string, cause?: unknown}} [extra]
   */
  constructor(code, message, extra = {}) {
    super(message, extra.cause !== undefined ? { cause: extra.cause } : undefined);
    this.name = 'MdcError';
    this.code = code;
    this.id = extra.id ?? null;
    if (extra.path) this.path = extra.path;
    this.known = ERROR_CODES.includes(code) || TRANSPORT_CODES.includes(code);
    this.retryable = RETRYABLE.has(code);
  }

  /** The error a server `error` message describes. */
  static fromServer(m) {
    return new MdcError(String(m.code), String(m.message ?? m.code), { id: m.id ?? null, path: m.path });
  }
}

/** Transport failures: the connection, not the request, went wrong. */
export class MdcConnectionError extends MdcError {
  constructor(code, message, extra = {}) {
    super(code, message, extra);
    this.name = 'MdcConnectionError';
  }
}
