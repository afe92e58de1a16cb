#!/usr/bin/env bash
# Validate the deployment files without a container engine or a running systemd:
#   1. systemd-analyze verify        deploy/systemd/antisway.service and antisway@.service (as
#                                    antisway@sts01), any warning fails; RestartPreventExitStatus=2,
#                                    no RUST_LOG
#   2. systemd-analyze security      offline exposure score must stay <= 1.5 (--threshold takes tenths: 15)
#      systemd-sysusers              deploy/systemd/antisway.sysusers creates the user (temp root)
#   3. promtool check config         deploy/compose/prometheus/prometheus.yml
#   4. promtool check rules          deploy/compose/prometheus/alerts.yml
#   5. promtool test rules           deploy/compose/prometheus/alerts_test.yml (alerts fire as documented)
#   6. promtool check rules          every PromQL expression of the Grafana dashboard (syntax)
#   7. amtool check-config           deploy/compose/alertmanager/alertmanager.yml
#      docker-compose config -q      deploy/compose/docker-compose.yml (no version:, healthchecks)
#   8. JSON syntax                   deploy/compose/grafana/dashboards/*.json
# Exits non-zero on the first failure. Run from anywhere: deploy/check.sh
#
# The ExecStart trick: `systemd-analyze verify` refuses a unit whose ExecStart binary does not
# exist, and this check must not need /usr/bin/antisway installed (CI, a dev box). So the
# unit is copied to a temp dir under its own name with ExecStart pointed at a temp executable
# stub; everything else in the unit is verified byte for byte as shipped.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
need() { command -v "$1" >/dev/null 2>&1 || fail "$1 not found (install: $2)"; }

need systemd-analyze systemd
need promtool prometheus
need amtool prometheus-alertmanager
need docker-compose docker-compose
need python3 python3

# ANTISWAY_CHECK_UNIT: check another unit file instead (the tests use it to prove a broken
# unit fails). Default: both shipped units, the single-crane one and the per-crane template.
if [ -n "${ANTISWAY_CHECK_UNIT:-}" ]; then
  units=("$ANTISWAY_CHECK_UNIT")
else
  units=("$here/systemd/antisway.service" "$here/systemd/antisway@.service")
fi
mkdir -p "$tmp/bin"
printf '#!/bin/sh\nexit 0\n' >"$tmp/bin/antisway"
chmod 0755 "$tmp/bin/antisway"
for unit in "${units[@]}"; do
  name="$(basename "$unit")"
  echo "== systemd-analyze verify $name"
  grep -Eq '^ExecStart=/usr/bin/antisway run --config /etc/antisway/(antisway|%i)\.toml$' "$unit" \
    || fail "$name: ExecStart changed: update deploy/check.sh, Cargo.toml [package.metadata.deb] and docs/operations.md together"
  grep -q '^RestartPreventExitStatus=2$' "$unit" \
    || fail "$name: RestartPreventExitStatus=2 missing (a bad setting would restart forever)"
  if grep -q '^Environment=.*RUST_LOG' "$unit"; then
    fail "$name: sets RUST_LOG, which overrides telemetry.log_level from the settings file"
  fi
  sed "s|/usr/bin/antisway|$tmp/bin/antisway|g" "$unit" >"$tmp/$name"
  # A template is checked as an instance of itself (antisway@sts01.service).
  check="$tmp/${name/@./@sts01.}"
  # verify prints warnings (unknown keys, bad values) but still exits 0: treat any output as failure.
  out="$(systemd-analyze verify --man=no "$check" 2>&1)" || fail "systemd-analyze verify: $out"
  [ -z "$out" ] || fail "systemd-analyze verify reported: $out"
  echo "   ok"
  echo "== systemd-analyze security --offline $name (threshold 1.5, given as 15 tenths)"
  score="$(systemd-analyze security --offline=yes --threshold=15 "$check" 2>&1)" \
    || fail "$name: exposure above 1.5 (or security check failed): $(echo "$score" | tail -1)"
  echo "   $(echo "$score" | grep 'Overall exposure' | sed 's/^→ //')"
done

echo "== systemd-sysusers deploy/systemd/antisway.sysusers (into a temp root)"
mkdir -p "$tmp/root/usr/lib/sysusers.d" "$tmp/root/etc"
cp "$here/systemd/antisway.sysusers" "$tmp/root/usr/lib/sysusers.d/antisway.conf"
out="$(systemd-sysusers --root="$tmp/root" 2>&1)" || fail "systemd-sysusers: $out"
grep -q '^antisway:' "$tmp/root/etc/passwd" || fail "systemd-sysusers created no antisway user: $out"
echo "   ok"

echo "== promtool check config"
promtool check config "$here/compose/prometheus/prometheus.yml"
echo "== promtool check rules"
promtool check rules "$here/compose/prometheus/alerts.yml"
echo "== promtool test rules"
promtool test rules "$here/compose/prometheus/alerts_test.yml"

echo "== dashboard PromQL (promtool check rules on every panel expression)"
python3 - "$here/compose/grafana/dashboards" "$tmp/dashboard_rules.yml" <<'PY'
import json, pathlib, sys
exprs = []
for f in sorted(pathlib.Path(sys.argv[1]).glob("*.json")):
    d = json.loads(f.read_text())  # also the JSON syntax check
    for p in d.get("panels", []):
        for t in p.get("targets", []):
            exprs.append((f.name, p.get("title", "?"), t["expr"]))
if not exprs:
    sys.exit("no dashboard expressions found")
with open(sys.argv[2], "w") as out:
    out.write("groups:\n  - name: dashboard\n    rules:\n")
    for i, (_, _, e) in enumerate(exprs):
        out.write(f"      - record: dashboard:expr{i}\n        expr: {json.dumps(e)}\n")
print(f"   {len(exprs)} expressions")
PY
promtool check rules "$tmp/dashboard_rules.yml" >/dev/null || promtool check rules "$tmp/dashboard_rules.yml"
echo "   ok"

echo "== amtool check-config"
amtool check-config "$here/compose/alertmanager/alertmanager.yml" >/dev/null \
  || amtool check-config "$here/compose/alertmanager/alertmanager.yml"
echo "   ok"

echo "== docker-compose config -q"
(cd "$here/compose" && docker-compose config -q)
# The obsolete top-level version key, and every service but the webhook sink health-checked.
! grep -q '^version:' "$here/compose/docker-compose.yml" || fail "docker-compose.yml: drop the obsolete version: key"
(cd "$here/compose" && docker-compose config) | python3 -c '
import sys, yaml
c = yaml.safe_load(sys.stdin)
missing = [n for n, s in c["services"].items() if n != "webhook" and "healthcheck" not in s]
if missing:
    sys.exit("docker-compose.yml: no healthcheck for " + ", ".join(missing))
' || fail "compose healthchecks"
echo "   ok"

echo "deploy/check.sh: all checks passed"
