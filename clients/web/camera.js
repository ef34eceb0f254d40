// Camera moves of the viewer: orbit, pan, dolly, fly (move and look). Pure
// functions on {origin, target, up, vfov_deg}; the viewer sends the result
// as a camera edit.

export const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
export const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
export const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
export const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
export const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
export const len = (a) => Math.hypot(a[0], a[1], a[2]);
export const norm = (a) => scale(a, 1 / (len(a) || 1));
export function rotate(v, axis, ang) { // Rodrigues
  const k = norm(axis), c = Math.cos(ang), s = Math.sin(ang);
  return add(add(scale(v, c), scale(cross(k, v), s)), scale(k, dot(k, v) * (1 - c)));
}

// the camera's right, true up and forward unit vectors
export function basis(cam) {
  const fwd = norm(sub(cam.target, cam.origin));
  let right = cross(fwd, norm(cam.up));
  if (len(right) < 1e-9) right = cross(fwd, [0, 0, 1]);
  right = norm(right);
  return { fwd, right, up: cross(right, fwd) };
}

// Orbit the origin around the target: dx, dy in radians (yaw about the
// up vector, pitch about the right vector, kept away from the poles).
export function orbit(cam, dx, dy) {
  const up = norm(cam.up);
  let off = rotate(sub(cam.origin, cam.target), up, -dx);
  const right = cross(up, norm(off));
  const pitched = rotate(off, right, dy);
  if (Math.abs(dot(norm(pitched), up)) < 0.98) off = pitched;
  return { ...cam, origin: add(cam.target, off) };
}

// Pan: move origin and target together in the image plane. dx, dy are
// fractions of the image height (the point under the pointer follows it).
export function pan(cam, dx, dy) {
  const { right, up } = basis(cam);
  const d = len(sub(cam.target, cam.origin));
  const h = 2 * d * Math.tan(((cam.vfov_deg || 40) * Math.PI) / 360);
  const move = add(scale(right, -dx * h), scale(up, dy * h));
  return { ...cam, origin: add(cam.origin, move), target: add(cam.target, move) };
}

// Dolly: scale the distance to the target by factor.
export function dolly(cam, factor) {
  const off = sub(cam.origin, cam.target);
  const l = len(off);
  const nl = Math.min(1e4, Math.max(1e-3, l * factor));
  return { ...cam, origin: add(cam.target, scale(off, nl / (l || 1))) };
}

// Fly: move origin and target by (right, up, forward) distances.
export function fly(cam, r, u, f) {
  const b = basis(cam);
  const move = add(add(scale(b.right, r), scale(norm(cam.up), u)), scale(b.fwd, f));
  return { ...cam, origin: add(cam.origin, move), target: add(cam.target, move) };
}

// Mouse look: turn the view direction about the origin (yaw, pitch in
// radians); the target keeps its distance.
export function look(cam, yaw, pitch) {
  const up = norm(cam.up);
  let dir = rotate(sub(cam.target, cam.origin), up, -yaw);
  const right = cross(norm(dir), up);
  const pitched = rotate(dir, right, -pitch);
  if (Math.abs(dot(norm(pitched), up)) < 0.98) dir = pitched;
  return { ...cam, target: add(cam.origin, dir) };
}
