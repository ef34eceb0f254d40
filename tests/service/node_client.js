// A second, independent client of rayd serve: node's `ws` (Debian node-ws).
// Creates a session over HTTP, takes frames from the stream, checks their
// header, sends an edit and waits for its ack and a frame that reflects it.
// Prints "N passed, N failed". Bounded: everything within 30 s.
'use strict';
const WebSocket = require('/usr/share/nodejs/ws');
const http = require('http');

const base = process.argv[2];
let passed = 0, failed = 0;
function check(name, cond, detail) {
  if (cond) { passed++; console.log('ok ' + name); }
  else { failed++; console.log('FAIL ' + name + ' ' + JSON.stringify(detail || '')); }
}
function post(path, body) {
  return new Promise((resolve, reject) => {
    const req = http.request(base + path, {method: 'POST'}, (res) => {
      let data = '';
      res.on('data', (c) => data += c);
      res.on('end', () => resolve({status: res.statusCode, body: JSON.parse(data)}));
    });
    req.on('error', reject);
    req.end(JSON.stringify(body));
  });
}
const timer = setTimeout(() => { check('finished_in_time', false); done(); }, 30000);
function done() {
  clearTimeout(timer);
  console.log(passed + ' passed, ' + failed + ' failed');
  process.exit(failed ? 1 : 0);
}

(async () => {
  const s = await post('/api/v1/sessions', {scene: 'builtin:cornell', width: 80, height: 60});
  check('node_create', s.status === 201 && s.body.token.length === 32, s);
  const url = base.replace('http://', 'ws://') + '/api/v1/sessions/' + s.body.id + '/stream?token=' + s.body.token;
  const ws = new WebSocket(url);
  let frames = 0, ackSeq = 0, reflected = false;
  ws.on('message', (data, isBinary) => {
    if (!isBinary) {
      const m = JSON.parse(data.toString());
      if (m.type === 'ack' && m.ref === 'n1') ackSeq = m.edit_seq;
      return;
    }
    const b = Buffer.from(data);
    const magic = b.toString('latin1', 0, 4), w = b.readUInt32LE(56), h = b.readUInt32LE(60);
    const editSeq = Number(b.readBigUInt64LE(48)), payload = b.readUInt32LE(92);
    if (++frames === 2) {
      check('node_frame_header', magic === 'RAYD' && w === 80 && h === 60 && b[64] === 1 &&
            b.length === 128 + payload, {magic, w, h});
      ws.send(JSON.stringify({type: 'exposure', stops: 1, id: 'n1'}));
    }
    if (ackSeq && editSeq >= ackSeq && !reflected) {
      reflected = true;
      check('node_edit_reflected', true);
      ws.close(1000, 'done');
    }
  });
  ws.on('close', (code) => {
    check('node_clean_close', code === 1000 && reflected, code);
    done();
  });
  ws.on('error', (e) => { check('node_no_error', false, String(e)); done(); });
})();
