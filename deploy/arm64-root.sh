#!/usr/bin/env bash
# Release check: install lanepilot into a Debian bookworm arm64 root under emulation, as a user would on a Pi.
#
#   sudo deploy/arm64-root.sh [--work DIR] [--fresh] [--role single|A|B] [--mirror URL] [--system-numpy]
#
# Raspberry Pi OS 64-bit is Debian bookworm arm64 plus the Raspberry Pi archive (kernel, firmware, libcamera,
# picamera2). This script builds the Debian part with debootstrap and runs it through qemu-user-static
# (binfmt_misc), then, inside it with chroot:
#   1. checks that PyPI has an aarch64 wheel for each of lanepilot's requirements (a missing one would be
#      built from source: hours on a Pi, longer under emulation), one line per missing wheel;
#   2. runs deploy/install-pi.sh --role ROLE with the root's own apt and pip, as root, as on a Pi
#      (picamera2 is not in Debian: the install script must say so in one line and install the rest);
#   3. checks the installed systemd units with systemd-analyze verify, and the udev rule with udevadm;
#   4. runs `lanepilot doctor`, and `lanepilot run --source synthetic --frames 200` on the virtual serial port.
# --system-numpy first installs Debian's python3-numpy (1.24), as python3-picamera2 brings it on a Pi: the
# install then keeps the venv's numpy below 2, the path every camera board takes.
# Each step's wall time is reported at the end. The root is kept in the work directory (default
# /var/tmp/lanepilot-arm64) and reused by the next run; --fresh builds it again.
#
# Exit codes: 0 every step passed; 3 blocked by the environment (no aarch64 wheels, no emulation); 1 a failure.
# Needs root (debootstrap, chroot, mounts), Debian's debootstrap and qemu-user-static (installed with apt-get
# when missing) and a kernel with binfmt_misc. The debootstrap runs niced; expect 10-30 minutes for it on two
# cores, and far less when the root is reused.
set -Eeuo pipefail

readonly PROG="arm64-root"
readonly SUITE="bookworm"
readonly SRC_IN_ROOT="/usr/src/lanepilot"
readonly VENV_BIN="/opt/lanepilot/venv/bin"
readonly SOURCE_EXCLUDES=(.git .venv venv build dist '*.egg-info' __pycache__ '*.pyc' .pytest_cache .ruff_cache
  runs)

DEPLOY_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
REPO=$(cd "$DEPLOY_DIR/.." && pwd)
WORK="/var/tmp/lanepilot-arm64"
FRESH=0
SYSTEM_NUMPY=0
ROLE="single"
MIRROR=""
ROOT=""
MOUNTED=()
STEP_NAMES=()
STEP_TIMES=()
STEP_RESULTS=()
MISSING_WHEELS=()
BLOCKED=0
FAILED=0

say() { printf '%s: %s\n' "$PROG" "$*"; }
die() {
  printf '%s: error: %s\n' "$PROG" "$*" >&2
  exit 1
}

usage() {
  sed -n '2,/^set -Eeuo/{/^set -Eeuo/d;s/^# \{0,1\}//;p}' "${BASH_SOURCE[0]}"
}

parse_args() {
  while [ $# -gt 0 ]; do
    case "$1" in
      --work) [ $# -ge 2 ] || die "--work needs a directory"; WORK=$2; shift 2 ;;
      --fresh) FRESH=1; shift ;;
      --system-numpy) SYSTEM_NUMPY=1; shift ;;
      --role) [ $# -ge 2 ] || die "--role needs single, A or B"; ROLE=$2; shift 2 ;;
      --mirror) [ $# -ge 2 ] || die "--mirror needs a Debian mirror URL"; MIRROR=$2; shift 2 ;;
      -h | --help) usage; exit 0 ;;
      *) die "unknown argument: $1 (see --help)" ;;
    esac
  done
  case "$ROLE" in single | A | B) ;; *) die "--role $ROLE: expected single, A or B" ;; esac
  case "$WORK" in /*) ;; *) die "--work must be an absolute path, got: $WORK" ;; esac
  ROOT="$WORK/root"
}

# step NAME FUNCTION: run one step, time it, record passed / failed / blocked / skipped.
# A step function returns 0 (passed), 3 (blocked by the environment), 4 (skipped), anything else (failed).
step() {
  local name=$1 fn=$2 start rc=0 result
  say "---- $name"
  start=$(date +%s.%N)
  "$fn" || rc=$?
  case "$rc" in
    0) result="passed" ;;
    3) result="blocked"; BLOCKED=1 ;;
    4) result="skipped" ;;
    *) result="FAILED (exit $rc)"; FAILED=1 ;;
  esac
  STEP_NAMES+=("$name")
  STEP_TIMES+=("$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')")
  STEP_RESULTS+=("$result")
  say "$name: $result"
}

# in_root CMD...: a command inside the root with a clean environment, as a login on the Pi would have it
# (nothing of this machine's pip or Python settings leaks in).
in_root() {
  chroot "$ROOT" /usr/bin/env -i PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    HOME=/root LANG=C.UTF-8 TERM=dumb "$@"
}

# ---- host tools and emulation ---------------------------------------------------------------------------

host_tools() {
  [ "$(id -u)" = 0 ] || { say "must run as root (debootstrap, chroot and mounts need it)"; return 1; }
  local missing=()
  command -v debootstrap >/dev/null || missing+=(debootstrap)
  [ -e /usr/bin/qemu-aarch64-static ] || missing+=(qemu-user-static)
  command -v update-binfmts >/dev/null || missing+=(binfmt-support)
  if [ "${#missing[@]}" -gt 0 ]; then
    say "installing ${missing[*]} with apt-get"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null ||
      { say "apt-get could not install ${missing[*]}"; return 3; }
  fi
  if [ ! -e /proc/sys/fs/binfmt_misc/register ]; then
    mount -t binfmt_misc binfmt_misc /proc/sys/fs/binfmt_misc 2>/dev/null ||
      { say "binfmt_misc cannot be mounted here: arm64 programs cannot run under emulation"; return 3; }
  fi
  if ! grep -qs '^enabled' /proc/sys/fs/binfmt_misc/qemu-aarch64; then
    update-binfmts --enable qemu-aarch64 >/dev/null 2>&1 || true
  fi
  grep -qs '^enabled' /proc/sys/fs/binfmt_misc/qemu-aarch64 ||
    { say "qemu-aarch64 is not registered with binfmt_misc: arm64 programs cannot run"; return 3; }
  say "emulation: $(grep -m1 interpreter /proc/sys/fs/binfmt_misc/qemu-aarch64)"
}

# ---- the root -------------------------------------------------------------------------------------------

unmount_all() {
  local i
  for ((i = ${#MOUNTED[@]} - 1; i >= 0; i--)); do
    umount "${MOUNTED[$i]}" 2>/dev/null || umount -l "${MOUNTED[$i]}" 2>/dev/null || true
  done
  MOUNTED=()
}
trap unmount_all EXIT
trap 'exit 130' INT TERM

bootstrap() {
  if [ "$FRESH" = 1 ] && [ -d "$ROOT" ]; then
    if grep -qs " $ROOT/" /proc/mounts; then
      say "something is still mounted under $ROOT; not removing it"
      return 1
    fi
    rm -rf --one-file-system -- "$ROOT"
  fi
  if [ -f "$ROOT/.lanepilot-debootstrap-done" ]; then
    say "reusing the root in $ROOT (built $(cat "$ROOT/.lanepilot-debootstrap-done")); --fresh builds it again"
    return 0
  fi
  mkdir -p "$WORK"
  # minbase plus what a Raspberry Pi OS Lite image has that the install relies on: systemd (units,
  # systemd-analyze), udev (rules), Python 3.11 with venv, CA certificates (apt and pip over TLS).
  local include=systemd,udev,python3,python3-venv,ca-certificates,kmod,procps
  local args=(--arch=arm64 --variant=minbase "--include=$include" "$SUITE" "$ROOT")
  [ -n "$MIRROR" ] && args+=("$MIRROR")
  if ! nice -n 10 debootstrap "${args[@]}" >"$WORK/debootstrap.log" 2>&1; then
    say "debootstrap failed; the last lines of $WORK/debootstrap.log:"
    tail -n 5 "$WORK/debootstrap.log" | sed "s/^/$PROG:   /"
    return 1
  fi
  date -u +%FT%TZ >"$ROOT/.lanepilot-debootstrap-done"
  say "root: $(in_root uname -m) Debian $(cat "$ROOT/etc/debian_version"), $(du -sh "$ROOT" | cut -f1)"
}

# mount_on TYPE OPTIONS DIR: a fresh filesystem for the root, never a bind of this machine's own, so
# nothing done inside (a pty, shared memory) reaches the machine's /dev.
mount_on() {
  local type=$1 opts=$2 dir=$3
  mkdir -p "$dir"
  mountpoint -q "$dir" && return 0
  mount -t "$type" -o "$opts" "$type" "$dir"
  MOUNTED+=("$dir")
}

mount_root() {
  mount_on proc nosuid,nodev,noexec "$ROOT/proc"
  mount_on sysfs ro,nosuid,nodev,noexec "$ROOT/sys"
  mount_on tmpfs mode=0755,nosuid "$ROOT/dev"
  local node name kind major minor
  for node in "null c 1 3" "zero c 1 5" "full c 1 7" "random c 1 8" "urandom c 1 9" "tty c 5 0"; do
    read -r name kind major minor <<<"$node"
    [ -e "$ROOT/dev/$name" ] || mknod -m 666 "$ROOT/dev/$name" "$kind" "$major" "$minor"
  done
  mount_on devpts newinstance,ptmxmode=0666,mode=0620 "$ROOT/dev/pts"
  ln -sf pts/ptmx "$ROOT/dev/ptmx"
  # Zenoh's shared memory: the root's own /dev/shm.
  mount_on tmpfs mode=1777,nosuid,nodev "$ROOT/dev/shm"
  mount_on tmpfs mode=0755,nosuid,nodev "$ROOT/run"
  cp -L /etc/resolv.conf "$ROOT/etc/resolv.conf"
  trust_host_cas
}

# The root reaches the network through this machine. Where this machine's TLS goes through a proxy with its
# own CA (added to /usr/local/share/ca-certificates, as Debian has local CAs added), the root must trust the
# same CAs, or pip fails with "certificate verify failed" before it sees a single wheel.
trust_host_cas() {
  local local_cas=/usr/local/share/ca-certificates
  compgen -G "$local_cas/*.crt" >/dev/null || return 0
  if ! diff -qr "$local_cas" "$ROOT$local_cas" >/dev/null 2>&1; then
    mkdir -p "$ROOT$local_cas"
    cp -L "$local_cas"/*.crt "$ROOT$local_cas/"
    in_root update-ca-certificates >/dev/null
    say "the root trusts this machine's local CA certificates too ($(find "$local_cas" -name '*.crt' | wc -l))"
  fi
}

copy_checkout() {
  local excludes=() name
  for name in "${SOURCE_EXCLUDES[@]}"; do
    excludes+=("--exclude=$name")
  done
  rm -rf -- "${ROOT:?}$SRC_IN_ROOT"
  mkdir -p "$ROOT$SRC_IN_ROOT"
  tar -C "$REPO" "${excludes[@]}" -cf - . | tar -C "$ROOT$SRC_IN_ROOT" -xf -
  say "checkout copied to $SRC_IN_ROOT in the root"
}

# ---- what pip would have to build ------------------------------------------------------------------------

requirements() {
  in_root python3 -c '
import sys, tomllib
with open(sys.argv[1], "rb") as f:
    print("\n".join(tomllib.load(f)["project"]["dependencies"]))' "$SRC_IN_ROOT/pyproject.toml"
}

# python3-numpy from Debian, as python3-picamera2 would bring it on a camera board.
system_numpy() {
  in_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends python3-numpy \
    >"$WORK/system-numpy.log" 2>&1 || { tail -n 5 "$WORK/system-numpy.log"; return 1; }
  say "Debian's numpy $(in_root python3 -c 'import numpy; print(numpy.__version__)') is installed in the root"
}

# The constraints install-pi.sh gives pip: numpy on the system's major version.
numpy_constraint() {
  case "$(in_root python3 -c 'import numpy; print(numpy.__version__)' 2>/dev/null || true)" in
    1.*) printf 'numpy<2\n' ;;
    *) ;;
  esac
}

# For each requirement, ask the root's pip (its platform tags are aarch64's) for wheels only. A requirement
# it cannot satisfy with wheels names the package that would be built from source.
wheels() {
  in_root python3 -m venv /var/tmp/wheel-check >/dev/null || { say "python3 -m venv failed in the root"; return 1; }
  local req out name
  numpy_constraint >"$ROOT/var/tmp/wheel-check/constraints.txt"
  while IFS= read -r req; do
    [ -n "$req" ] || continue
    if out=$(in_root /var/tmp/wheel-check/bin/python -m pip download --disable-pip-version-check --no-input \
      --retries 1 --only-binary=:all: -c /var/tmp/wheel-check/constraints.txt --dest /var/tmp/wheel-check/dl \
      "$req" 2>&1); then
      say "aarch64 wheels found: $req"
    else
      name=$(printf '%s\n' "$out" | sed -n 's/.*No matching distribution found for \(.*\)$/\1/p' | tail -n 1)
      MISSING_WHEELS+=("${name:-$req}")
      say "no aarch64 wheel for ${name:-$req} (needed by $req): pip would build it from source, hours on a Pi"
    fi
  done < <(requirements)
  rm -rf -- "$ROOT/var/tmp/wheel-check"
  [ "${#MISSING_WHEELS[@]}" = 0 ] || return 3
}

# ---- the install, the units, the run ----------------------------------------------------------------------

install_pi() {
  local env=() rc=0
  if [ "${#MISSING_WHEELS[@]}" -gt 0 ]; then
    # Building numpy, OpenCV or Zenoh from source under emulation takes hours: stop at the first missing wheel.
    env=(PIP_ONLY_BINARY=:all:)
    say "wheels are missing: pip runs with PIP_ONLY_BINARY=:all: and stops at the first one"
  fi
  in_root "${env[@]}" bash "$SRC_IN_ROOT/deploy/install-pi.sh" --role "$ROLE" >"$WORK/install.log" 2>&1 || rc=$?
  sed "s/^/  /" "$WORK/install.log"
  if [ "$rc" != 0 ] && [ "${#MISSING_WHEELS[@]}" -gt 0 ]; then
    say "install-pi.sh stopped (exit $rc) at the pip install: no aarch64 wheels for ${MISSING_WHEELS[*]}"
    return 3
  fi
  [ "$rc" = 0 ] || return 1
  local built
  built=$(sed -n 's/.*Building wheel for \([^ ]*\) .*started$/\1/p' "$WORK/install.log" | grep -vx lanepilot |
    sort -u | tr '\n' ' ' || true)
  if [ -n "$built" ]; then
    say "built from source by pip (hours on a Pi for a C extension): $built"
  else
    say "pip built no wheel from source but lanepilot's own (pure Python)"
  fi
  in_root bash "$SRC_IN_ROOT/deploy/install-pi.sh" --role "$ROLE" >"$WORK/install-again.log" 2>&1 ||
    { say "the second install-pi.sh run failed: $WORK/install-again.log"; return 1; }
  grep -q ' 0 change(s)' "$WORK/install-again.log" ||
    { say "a second install-pi.sh run changed something: $(grep -m3 'change:' "$WORK/install-again.log")"; return 1; }
  say "a second install-pi.sh run changed nothing"
}

installed() { [ -x "$ROOT$VENV_BIN/lanepilot" ]; }

units() {
  local unit out rc=0 files=()
  for unit in lanepilot.service lanepilot-board-a.service lanepilot-board-b.service; do
    if [ -f "$ROOT/etc/systemd/system/$unit" ]; then
      files+=("/etc/systemd/system/$unit")
    else
      files+=("$SRC_IN_ROOT/deploy/systemd/$unit")
    fi
  done
  # Not booted: verify loads each unit and its dependencies the way systemd would, and checks ExecStart.
  if out=$(in_root systemd-analyze verify "${files[@]}" 2>&1); then
    say "systemd-analyze verify: ${files[*]}: no complaints"
  else
    rc=1
    printf '%s\n' "$out" | sed "s/^/  /"
    if ! installed && ! printf '%s\n' "$out" | grep -v "$VENV_BIN/lanepilot" | grep -q .; then
      say "the only complaint is the missing $VENV_BIN/lanepilot: the install was blocked"
      rc=3
    fi
  fi
  local rule=/etc/udev/rules.d/99-lanepilot-arduino.rules
  [ -f "$ROOT$rule" ] || rule="$SRC_IN_ROOT/deploy/udev/99-lanepilot-arduino.rules"
  if [ "$rule" != /etc/udev/rules.d/99-lanepilot-arduino.rules ]; then
    install -D -m 644 "$ROOT$rule" "$ROOT/etc/udev/rules.d/99-lanepilot-arduino.rules"
  fi
  # bookworm's udev (252) has no `udevadm verify` (254+); `udevadm test` parses every rules file and
  # names any line it cannot.
  out=$(in_root udevadm test /sys/class/tty/tty0 2>&1 || true)
  if printf '%s\n' "$out" | grep -i '99-lanepilot-arduino.rules' | grep -qiE 'invalid|error|fail|unknown'; then
    printf '%s\n' "$out" | grep -i '99-lanepilot-arduino' | sed "s/^/  /"
    rc=1
  elif printf '%s\n' "$out" | grep -q 'Reading rules file: /etc/udev/rules.d/99-lanepilot-arduino.rules'; then
    say "udevadm test read 99-lanepilot-arduino.rules without complaint"
  else
    say "udevadm test did not report reading the rule; its output is in $WORK/udevadm.log"
    printf '%s\n' "$out" >"$WORK/udevadm.log"
  fi
  return "$rc"
}

# in_root_logged LOG CMD...: a command in the root, its output kept in LOG and shown (the last lines).
in_root_logged() {
  local log=$1 rc=0
  shift
  in_root "$@" >"$log" 2>&1 || rc=$?
  tail -n 12 "$log" | sed "s/^/  /"
  return "$rc"
}

doctor() {
  installed || { say "skipped: lanepilot is not installed in the root"; return 4; }
  in_root_logged "$WORK/doctor.log" "$VENV_BIN/lanepilot" doctor
}

synthetic_run() {
  installed || { say "skipped: lanepilot is not installed in the root"; return 4; }
  # Under emulation every stage imports numpy, OpenCV and Zenoh 10-20 times slower than on a Pi: the
  # launcher gets longer than its 30 s to see them all up.
  in_root_logged "$WORK/run.log" "$VENV_BIN/lanepilot" run --source synthetic --frames 200 \
    --set launcher.start_timeout_s=600
}

report() {
  local i
  say "==== summary (role $ROLE, root $ROOT)"
  for i in "${!STEP_NAMES[@]}"; do
    printf '%s: %-22s %8s s  %s\n' "$PROG" "${STEP_NAMES[$i]}" "${STEP_TIMES[$i]}" "${STEP_RESULTS[$i]}"
  done
  for i in "${MISSING_WHEELS[@]}"; do
    say "blocked: no aarch64 wheel for $i on the package index this machine reaches"
  done
}

main() {
  parse_args "$@"
  step "host tools" host_tools
  if [ "$FAILED$BLOCKED" = 00 ]; then
    step "debootstrap $SUITE arm64" bootstrap
  fi
  if [ "$FAILED$BLOCKED" = 00 ]; then
    mount_root
    copy_checkout
    if [ "$SYSTEM_NUMPY" = 1 ]; then
      step "python3-numpy (apt)" system_numpy
    fi
    step "aarch64 wheels" wheels
    step "install-pi.sh" install_pi
    step "systemd units, udev" units
    step "lanepilot doctor" doctor
    step "lanepilot run 200" synthetic_run
  fi
  report
  if [ "$FAILED" = 1 ]; then
    exit 1
  fi
  if [ "$BLOCKED" = 1 ]; then
    exit 3
  fi
}

main "$@"
