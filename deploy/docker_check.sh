#!/usr/bin/env bash
# Replay the Dockerfile's build stage without a container engine: every COPY (into WORKDIR)
# and every RUN of the first stage, in order, in an empty temp dir, with cargo offline.
# A file the crate needs but the Dockerfile does not copy (an include_str!, a bench the
# manifest declares) fails here the way `docker build` would.
#
#   deploy/docker_check.sh            cargo check  (default; see below)
#   ANTISWAY_DOCKER_CARGO=build deploy/docker_check.sh    the literal cargo build
#
# `cargo check` instead of `cargo build` in the RUN lines: it resolves the manifest, the
# lock file (--locked) and every include_str!/include_bytes!/mod file exactly like a build
# (they are expanded before type checking), so it fails on the same missing files; it only
# skips code generation and linking, which depend on no file of the build context. That
# saves a full LTO release build (minutes on 2 cores) per CI run.
#
# The temp dir's target dir is target/docker-check (kept between local runs; the registry
# cache is shared, nothing is downloaded: CARGO_NET_OFFLINE).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/.." && pwd)"
dockerfile="${ANTISWAY_DOCKERFILE:-$repo/Dockerfile}"
cargo_verb="${ANTISWAY_DOCKER_CARGO:-check}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
export CARGO_NET_OFFLINE=true
export CARGO_TARGET_DIR="${ANTISWAY_DOCKER_TARGET:-$repo/target/docker-check}"

# The build stage as a list of steps, one per line: "WORKDIR dir", "COPY src... dest",
# "RUN shell".
python3 - "$dockerfile" >"$tmp/steps" <<'PY'
import json, shlex, sys
text = open(sys.argv[1]).read().replace("\\\n", " ")
stage = 0
for raw in text.splitlines():
    line = raw.strip()
    if not line or line.startswith("#"):
        continue
    word, _, rest = line.partition(" ")
    word = word.upper()
    if word == "FROM":
        stage += 1
        if stage > 1:
            break
        continue
    if word in ("WORKDIR", "RUN"):
        print(json.dumps([word, rest.strip()]))
    elif word == "COPY":
        args = shlex.split(rest)
        if any(a.startswith("--from") for a in args):
            continue
        args = [a for a in args if not a.startswith("--")]
        print(json.dumps([word] + args))
if stage == 0:
    sys.exit("no FROM in the Dockerfile")
PY

root="$tmp/ctx"
mkdir -p "$root"
workdir="/"
while IFS= read -r step; do
  kind="$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])[0])' "$step")"
  case "$kind" in
    WORKDIR)
      workdir="$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])[1])' "$step")"
      mkdir -p "$root$workdir"
      echo "== WORKDIR $workdir"
      ;;
    COPY)
      mapfile -t args < <(python3 -c 'import json,sys; [print(a) for a in json.loads(sys.argv[1])[1:]]' "$step")
      dest="${args[-1]}"
      unset 'args[-1]'
      case "$dest" in /*) target="$root$dest" ;; *) target="$root$workdir/$dest" ;; esac
      echo "== COPY ${args[*]} $dest"
      for src in "${args[@]}"; do
        [ -e "$repo/$src" ] || { echo "FAIL: COPY $src: not in the build context" >&2; exit 1; }
        if [ -d "$repo/$src" ]; then
          mkdir -p "$target"
          cp -a "$repo/$src/." "$target/"
        else
          case "$dest" in */) mkdir -p "$target" ;; esac
          cp -a "$repo/$src" "$target"
        fi
      done
      ;;
    RUN)
      cmd="$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])[1])' "$step")"
      cmd="${cmd//cargo build /cargo $cargo_verb }"
      echo "== RUN $cmd"
      (cd "$root$workdir" && bash -euo pipefail -c "$cmd") || { echo "FAIL: RUN $cmd" >&2; exit 1; }
      ;;
  esac
done <"$tmp/steps"
echo "deploy/docker_check.sh: the build stage builds from exactly what the Dockerfile copies (cargo $cargo_verb)"
