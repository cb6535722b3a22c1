#!/usr/bin/env bash
# `lightbake view` end to end, without a browser: it serves the page, the plugin, three.js and the
# .glb, nothing else; a file without light maps is served with a warning saying why it looks
# unlit; a port in use is exit 1 naming the port; bad files are exit 1 naming the file; SIGINT
# stops it with exit 0. Skipped (77) when the build has no three.js (npm ci failed).
# usage: tests/view_test.sh <lightbake> <build-dir> <source-dir>
set -u
bin=$1
build=$2
src=$3
[ -f "$build/web/node_modules/three/build/three.module.js" ] ||
  { echo "SKIPPED: no three.js in $build/web (the build's npm ci failed: $build/web/npm-ci.log)"; exit 77; }
tmp=$(mktemp -d)
server=""
cleanup() {
  [ -n "$server" ] && kill -INT "$server" 2>/dev/null && wait "$server" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
failures=0
fail() {
  echo "FAIL: $*"
  failures=$((failures + 1))
}

"$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/baked" --texels-per-unit 4 --samples 1 --quiet 2>/dev/null ||
  fail "bake"
"$bin" convert "$src/examples/cornell_box.gltf" -o "$tmp/unlit.glb" 2>/dev/null || fail "convert"

start() {  # start <file>: a server on a free port; sets server and url
  "$bin" view "$1" --no-open --port 0 >"$tmp/view.out" 2>"$tmp/view.err" &
  server=$!
  url=""
  for _ in $(seq 1 100); do
    url=$(sed -n 's|.* at \(http://127.0.0.1:[0-9]*/\) .*|\1|p' "$tmp/view.out")
    [ -n "$url" ] && return 0
    sleep 0.05
  done
  fail "view $1 printed no URL: $(cat "$tmp/view.err")"
  return 1
}
stop() {
  kill -INT "$server"
  wait "$server"
  local code=$?
  server=""
  [ "$code" -eq 0 ] || fail "view exited $code on SIGINT, expected 0"
  grep -q "stopped (SIGINT)" "$tmp/view.err" || fail "view does not say it stopped"
}

if start "$tmp/baked/cornell_box.glb"; then
  python3 - "$url" "$tmp/baked/cornell_box.glb" <<'PY' || failures=$((failures + 1))
import socket, sys, urllib.error, urllib.request
url, glb = sys.argv[1].rstrip('/'), sys.argv[2]
port = int(url.rsplit(':', 1)[1])
bad = 0
def get(path):
    try:
        with urllib.request.urlopen(url + path) as r:
            return r.status, r.headers['Content-Type'], r.read()
    except urllib.error.HTTPError as e:
        return e.code, None, b''
for path, ctype in [('/', 'text/html'), ('/viewer/viewer.js', 'text/javascript'),
                    ('/lightbake-three/index.js', 'text/javascript'),
                    ('/three/build/three.module.js', 'text/javascript'),
                    ('/three/examples/jsm/controls/OrbitControls.js', 'text/javascript'),
                    ('/info.json', 'application/json'), ('/scene.glb', 'model/gltf-binary')]:
    status, got, body = get(path)
    if status != 200 or not (got or '').startswith(ctype):
        print(f'FAIL: {path}: {status} {got}'); bad += 1
status, _, body = get('/scene.glb')
if body != open(glb, 'rb').read():
    print('FAIL: /scene.glb is not the file'); bad += 1
for path in ['/three/package.json', '/viewer/%2e%2e/%2e%2e/etc/passwd', '/etc/passwd', '/nothing',
             '/three/src/Three.js']:
    status, _, _ = get(path)
    if status != 404:
        print(f'FAIL: {path}: {status}, expected 404'); bad += 1
# Raw requests a URL library would tidy up first.
for raw, want in [(b'GET /../../../etc/passwd HTTP/1.1\r\n\r\n', b' 404 '),
                  (b'GET /viewer/../../CMakeCache.txt HTTP/1.1\r\n\r\n', b' 404 '),
                  (b'POST / HTTP/1.1\r\nContent-Length: 0\r\n\r\n', b' 405 '),
                  (b'garbage\r\n\r\n', b' 400 ')]:
    s = socket.create_connection(('127.0.0.1', port))
    s.sendall(raw)
    answer = s.recv(100)
    s.close()
    if want not in answer:
        print(f'FAIL: {raw!r}: {answer!r}'); bad += 1
# An idle connection (a browser's pre-connect) does not hold up the others.
idle = socket.create_connection(('127.0.0.1', port))
status, _, _ = get('/info.json')
idle.close()
if status != 200:
    print('FAIL: an idle connection blocks the server'); bad += 1
sys.exit(1 if bad else 0)
PY
  # The same port again: exit 1, naming it.
  port=${url##*:}
  port=${port%/}
  "$bin" view "$tmp/baked/cornell_box.glb" --no-open --port "$port" >/dev/null 2>"$tmp/busy.err"
  code=$?
  [ "$code" -eq 1 ] || fail "view on a port in use exited $code, expected 1"
  grep -q "port $port .*in use" "$tmp/busy.err" || fail "the port-in-use error does not name port $port: $(cat "$tmp/busy.err")"
  stop
fi

if start "$tmp/unlit.glb"; then
  grep -q "no light maps (MOZ_lightmap)" "$tmp/view.err" || fail "view of an unlit file does not say why it looks unlit"
  python3 -c "import sys,urllib.request; sys.exit(urllib.request.urlopen(sys.argv[1] + 'scene.glb').status != 200)" "$url" ||
    fail "the unlit file is not served"
  stop
fi

"$bin" view "$tmp/missing.glb" --no-open >/dev/null 2>"$tmp/err"
[ $? -eq 1 ] && grep -q "missing.glb" "$tmp/err" || fail "view of a missing file: not exit 1 naming it"
printf 'not a glb' >"$tmp/broken.glb"
"$bin" view "$tmp/broken.glb" --no-open >/dev/null 2>"$tmp/err"
[ $? -eq 1 ] && grep -q "broken.glb" "$tmp/err" || fail "view of a broken file: not exit 1 naming it"
"$bin" view "$src/examples/cornell_box.gltf" --no-open >/dev/null 2>"$tmp/err"
[ $? -eq 1 ] && grep -q "self-contained .glb" "$tmp/err" || fail "view of a .gltf: not exit 1 saying why"
"$bin" view "$tmp/unlit.glb" --port 70000 >/dev/null 2>&1
[ $? -eq 2 ] || fail "view --port 70000 is not a usage error"
# render --tone, the curve the viewer offers too.
"$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/neutral.png" --size 16x12 --tone neutral >/dev/null 2>"$tmp/err" &&
  grep -q "tone curve neutral" "$tmp/err" || fail "render --tone neutral: $(cat "$tmp/err")"
"$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/x.png" --tone filmic >/dev/null 2>&1
[ $? -eq 2 ] || fail "render --tone filmic is not a usage error"
"$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/aces.png" --size 16x12 >/dev/null 2>&1 &&
  ! cmp -s "$tmp/aces.png" "$tmp/neutral.png" || fail "render --tone neutral draws what aces does"

# A binary with no web files beside it (nor installed): exit 1, saying where it looked.
mkdir -p "$tmp/bin"
cp "$bin" "$tmp/bin/lightbake"
LIGHTBAKE_WEB_DIR= "$tmp/bin/lightbake" view "$tmp/unlit.glb" --no-open >/dev/null 2>"$tmp/err"
[ $? -eq 1 ] && grep -q "$tmp/bin/web" "$tmp/err" || fail "view without web files: not exit 1 naming where it looked: $(cat "$tmp/err")"
[ "$failures" -eq 0 ] && echo "view: all passed"
[ "$failures" -eq 0 ]
