// index.js - the mdc JavaScript client: mdcd's mdc.v1 protocol (proto/PROTOCOL.md) over a
// WebSocket, in the browser (no dependencies) and in Node (pass the `ws` package's WebSocket).
// The three.js helper is a separate module: './three.js' (package export "mdc-client/three").
export { MdcClient, MdcStream, SUBPROTOCOL, PROTOCOL_VERSION, CLIENT_MINOR, tokenProtocol } from './client.js';
export { MdcError, MdcConnectionError, ERROR_CODES, TRANSPORT_CODES } from './errors.js';
export { decodeBinary, encodeBinary, HEADER_BYTES, KIND_FRAMES, KIND_IMU, KIND_RIG, FLAG_NONE, FLAG_CONTACTS } from './decode.js';
export { JOINTS, PARENTS } from './joints.js';
