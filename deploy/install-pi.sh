#!/usr/bin/env bash
# Install lanepilot on Raspberry Pi OS (64-bit) from the checkout this script lives in.
#
#   sudo deploy/install-pi.sh [--role single|A|B] [--firmware-tools] [--dry-run]
#
# Roles: single (one Pi: camera and Arduino), A (two boards: the camera board), B (two boards: the
# Arduino board). Steps: apt packages, a system user `lanepilot` (groups dialout, video), a venv at
# /opt/lanepilot/venv with lanepilot in it, /usr/local/bin/lanepilot, the udev rule for the Arduino, the
# serial console freed, /etc/lanepilot/lanepilot.toml (only when absent), the role's systemd unit enabled
# (not started), and a camera check. See deploy/README.md.
#
# Idempotent: every step checks first and changes only what differs, so a second run reports 0 changes.
# --dry-run prints each change it would make and makes none; it needs no root.
#
# For tests: LANEPILOT_ROOT (an absolute directory) prefixes every file path this script reads or writes
# (/etc, /opt, /boot, /usr/local); `systemctl` gets --root for enable/disable. Other commands (apt-get,
# useradd, usermod, udevadm, id, getent, dpkg-query, apt-cache) still act on the running system, so tests put
# recording stubs first on PATH. raspi-config is not used under LANEPILOT_ROOT (it knows only the live
# /boot); the script edits cmdline.txt itself. LANEPILOT_PYTHON overrides the system Python
# (default /usr/bin/python3, the one that sees apt's picamera2).
set -Eeuo pipefail

readonly PROG="install-pi"
readonly SERVICE_USER="lanepilot"
readonly SERVICE_GROUPS=(dialout video)
readonly PREFIX="/opt/lanepilot"
readonly VENV="$PREFIX/venv"
readonly STAMP="$VENV/.lanepilot-source"
readonly HOME_DIR="/var/lib/lanepilot"
readonly ETC_DIR="/etc/lanepilot"
readonly CONFIG="$ETC_DIR/lanepilot.toml"
readonly CERTS_DIR="$ETC_DIR/certs"
readonly UNIT_DIR="/etc/systemd/system"
readonly UDEV_RULE="/etc/udev/rules.d/99-lanepilot-arduino.rules"
readonly BIN_LINK="/usr/local/bin/lanepilot"
readonly ALL_UNITS=(lanepilot.service lanepilot-board-a.service lanepilot-board-b.service)
# Never copied into the venv's build, never part of the source stamp.
readonly SOURCE_EXCLUDES=(.git .venv venv build dist '*.egg-info' __pycache__ '*.pyc' .pytest_cache .ruff_cache
  runs)

DEPLOY_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
REPO=$(cd "$DEPLOY_DIR/.." && pwd)
ROOT=${LANEPILOT_ROOT:-}
ROOT=${ROOT%/}
SYS_PYTHON=${LANEPILOT_PYTHON:-/usr/bin/python3}

ROLE="single"
DRY_RUN=0
FIRMWARE_TOOLS=0
CHANGES=0
WARNINGS=0
REBOOT_NEEDED=0
NO_PI_CAMERA=0
TMP_DIR=""

usage() {
  cat <<EOF
usage: sudo $0 [--role single|A|B] [--firmware-tools] [--dry-run]

Install lanepilot on Raspberry Pi OS (64-bit) from this checkout ($REPO).

  --role single     one Pi with the camera and the Arduino (default): lanepilot.service
  --role A          two boards, the camera board: lanepilot-board-a.service
  --role B          two boards, the Arduino board: lanepilot-board-b.service
  --firmware-tools  also install avr-gcc and Debian's Arduino core, for 'lanepilot firmware build'
  --dry-run         print every change it would make, change nothing (no root needed)
  -h, --help        this text

Idempotent: run it again after a 'git pull' to update; unchanged steps are skipped. The unit is enabled,
not started: see deploy/README.md for the config, the certificates (two boards) and starting it.
EOF
}

say() { printf '%s: %s\n' "$PROG" "$*"; }
ok() { say "ok: $*"; }
warn() {
  WARNINGS=$((WARNINGS + 1))
  printf '%s: WARNING: %s\n' "$PROG" "$*" >&2
}
die() {
  printf '%s: error: %s\n' "$PROG" "$*" >&2
  exit 1
}

usage_error() {
  printf '%s: error: %s (see --help)\n' "$PROG" "$*" >&2
  exit 2
}

cleanup() {
  if [ -n "$TMP_DIR" ]; then
    rm -rf -- "$TMP_DIR"
  fi
}
trap cleanup EXIT
trap 'printf "%s: error: failed at line %s: %s\n" "$PROG" "$LINENO" "$BASH_COMMAND" >&2' ERR

# A system path as this script touches it: under LANEPILOT_ROOT when that is set.
p() { printf '%s%s' "$ROOT" "$1"; }

# act WHAT CMD...: the one way this script changes anything. Counted; only printed under --dry-run.
act() {
  local what=$1
  shift
  act_shown "$what" "$(printf '%q ' "$@")" "$@"
}

# act_shown WHAT SHOWN CMD...: the same, printing SHOWN instead of CMD (for this script's own functions).
act_shown() {
  local what=$1 shown=$2
  shift 2
  CHANGES=$((CHANGES + 1))
  if [ "$DRY_RUN" = 1 ]; then
    say "would: $what: ${shown% }"
    return 0
  fi
  say "change: $what: ${shown% }"
  "$@"
}

parse_args() {
  while [ $# -gt 0 ]; do
    case "$1" in
      --role)
        [ $# -ge 2 ] || usage_error "--role needs a value: single, A or B"
        ROLE=$2
        shift 2
        ;;
      --role=*)
        ROLE=${1#--role=}
        shift
        ;;
      --dry-run) DRY_RUN=1; shift ;;
      --firmware-tools) FIRMWARE_TOOLS=1; shift ;;
      -h | --help) usage; exit 0 ;;
      *) usage_error "unknown argument: $1" ;;
    esac
  done
  case "$ROLE" in
    single) UNIT="lanepilot.service" ;;
    A | a) ROLE="A"; UNIT="lanepilot-board-a.service" ;;
    B | b) ROLE="B"; UNIT="lanepilot-board-b.service" ;;
    *) usage_error "--role $ROLE: expected single, A or B" ;;
  esac
  HAS_CAMERA=0
  HAS_ARDUINO=0
  case "$ROLE" in
    single) HAS_CAMERA=1; HAS_ARDUINO=1 ;;
    A) HAS_CAMERA=1 ;;
    B) HAS_ARDUINO=1 ;;
  esac
}

preflight() {
  if [ -n "$ROOT" ]; then
    case "$ROOT" in
      /*) [ -d "$ROOT" ] || die "LANEPILOT_ROOT=$ROOT is not a directory" ;;
      *) die "LANEPILOT_ROOT must be an absolute path, got: $ROOT" ;;
    esac
    say "LANEPILOT_ROOT=$ROOT: file paths are under it"
  fi
  if [ "$(id -u)" != 0 ] && [ "$DRY_RUN" = 0 ]; then
    die "must run as root: sudo $0 --role $ROLE   (--dry-run shows what it would do, without root)"
  fi
  for f in "systemd/$UNIT" udev/99-lanepilot-arduino.rules lanepilot.toml.example; do
    [ -f "$DEPLOY_DIR/$f" ] || die "missing $DEPLOY_DIR/$f: run this script from a lanepilot checkout"
  done
  [ -f "$REPO/pyproject.toml" ] || die "no pyproject.toml in $REPO: run this script from a lanepilot checkout"
  local arch
  arch=$(uname -m)
  if [ "$arch" != aarch64 ]; then
    warn "this machine is $arch; the script targets Raspberry Pi OS 64-bit (aarch64)"
  fi
  if [ "$DRY_RUN" = 1 ]; then
    say "role $ROLE ($UNIT), dry run: nothing is changed"
  else
    say "role $ROLE ($UNIT)"
  fi
}

# ---- apt ------------------------------------------------------------------------------------------------

apt_packages() {
  # python3-venv: the venv (Debian splits it out). picamera2 comes from apt, never from PyPI: it must
  # match the installed libcamera, whose Python bindings exist only as the apt package python3-libcamera.
  # No python3-opencv (pip brings opencv-python-headless) and no libcap-dev (only the PyPI picamera2's
  # python-prctl would need it). avrdude flashes the Uno.
  local wanted=(python3-venv)
  [ "$HAS_CAMERA" = 1 ] && wanted+=(python3-picamera2)
  [ "$HAS_ARDUINO" = 1 ] && wanted+=(avrdude)
  [ "$FIRMWARE_TOOLS" = 1 ] && wanted+=(make gcc-avr avr-libc arduino-core-avr)
  local missing=() pkg
  for pkg in "${wanted[@]}"; do
    if [ "$(dpkg-query -W -f='${db:Status-Abbrev}' "$pkg" 2>/dev/null || true)" = "ii " ]; then
      continue
    fi
    missing+=("$pkg")
  done
  if [ "${#missing[@]}" = 0 ]; then
    ok "apt packages installed: ${wanted[*]}"
    return 0
  fi
  # picamera2 and libcamera come from the Raspberry Pi archive, which Raspberry Pi OS lists and plain Debian
  # (or an emulated root) does not: then everything else is installed without them, with one line saying so.
  # Checked before the update when apt's lists are loaded (so a second run changes nothing), and after it.
  local available=()
  for pkg in "${missing[@]}"; do
    if [ "$pkg" = python3-picamera2 ] && apt_candidate apt && ! apt_candidate "$pkg"; then
      no_pi_camera
      continue
    fi
    available+=("$pkg")
  done
  if [ "${#available[@]}" = 0 ]; then
    return 0
  fi
  act "refresh the apt package lists" env DEBIAN_FRONTEND=noninteractive apt-get update -q
  missing=("${available[@]}")
  available=()
  for pkg in "${missing[@]}"; do
    if [ "$pkg" = python3-picamera2 ] && ! apt_candidate "$pkg"; then
      no_pi_camera
      continue
    fi
    available+=("$pkg")
  done
  [ "${#available[@]}" -gt 0 ] || return 0
  # --no-install-recommends: python3-picamera2 would otherwise pull in Qt and OpenGL for previews.
  act "install apt packages" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
    "${available[@]}"
}

no_pi_camera() {
  NO_PI_CAMERA=1
  warn "python3-picamera2 is not in this system's apt sources (it comes from the Raspberry Pi archive," \
    "not Debian): installing without it; source = \"picamera\" will not work, camera:N (USB) will"
}

# Whether apt can install PKG: `apt-cache policy` prints a Candidate version, or nothing for a package that
# no source lists.
apt_candidate() {
  # grep reads it all (no -q): with pipefail, apt-cache killed by SIGPIPE would make the answer no.
  apt-cache policy "$1" 2>/dev/null | grep -E '^ *Candidate: [^(]' >/dev/null
}

# ---- the service user -----------------------------------------------------------------------------------

service_user() {
  if getent passwd "$SERVICE_USER" >/dev/null; then
    ok "user $SERVICE_USER exists"
  else
    # Its home is the unit's StateDirectory, which systemd creates; no login shell.
    act "create system user $SERVICE_USER" useradd --system --user-group --no-create-home \
      --home-dir "$HOME_DIR" --shell /usr/sbin/nologin --comment "lanepilot lane keeping" "$SERVICE_USER"
  fi
  local have="" group
  if getent passwd "$SERVICE_USER" >/dev/null; then
    have=" $(id -nG "$SERVICE_USER") "
  fi
  for group in "${SERVICE_GROUPS[@]}"; do
    if ! getent group "$group" >/dev/null; then
      warn "group $group does not exist on this system; $SERVICE_USER cannot join it"
      continue
    fi
    case "$have" in
      *" $group "*) ok "$SERVICE_USER is in group $group" ;;
      *) act "add $SERVICE_USER to group $group" usermod -aG "$group" "$SERVICE_USER" ;;
    esac
  done
}

# ---- the venv and lanepilot in it -----------------------------------------------------------------------

# pip constraints for the venv. python3-picamera2 brings Debian's numpy and simplejpeg, a C extension
# built against that numpy. lanepilot needs numpy >= 1.26, newer than Bookworm's 1.24, so pip puts a numpy
# in the venv that shadows Debian's; if that one were 2.x, `import picamera2` would fail (numpy 1.x and
# 2.x are binary incompatible: "numpy.dtype size changed"). So keep the venv's numpy on the system's major
# version. pip then picks an opencv-python-headless that supports it.
pip_constraints() {
  local version
  version=$("$SYS_PYTHON" -c 'import numpy; print(numpy.__version__)' 2>/dev/null || true)
  case "$version" in
    1.*) printf 'numpy<2\n' ;;
    *) ;;
  esac
}

# A digest of what would be installed: the checkout's files, the Python and the constraints. The venv
# keeps the digest of its last install, so an unchanged checkout is not reinstalled.
source_stamp() {
  local prune=() name
  for name in "${SOURCE_EXCLUDES[@]}"; do
    prune+=(-name "$name" -o)
  done
  {
    printf 'python %s\n' "$("$SYS_PYTHON" -c 'import sys; print(sys.version)')"
    printf 'constraints %s\n' "$(pip_constraints | tr '\n' ' ')"
    (cd "$REPO" && find . \( "${prune[@]}" -false \) -prune -o -type f -print0 | LC_ALL=C sort -z |
      xargs -0 -r sha256sum)
  } | sha256sum | cut -d' ' -f1
}

# Copy the checkout without caches and build output, so the build neither writes root-owned files into
# the checkout nor picks up stale ones.
copy_source() {
  local dest=$1 excludes=() name
  for name in "${SOURCE_EXCLUDES[@]}"; do
    excludes+=("--exclude=$name")
  done
  tar -C "$REPO" "${excludes[@]}" -cf - . | tar -C "$dest" -xf -
}

PIP_INSTALL=(-m pip install --disable-pip-version-check --no-input --root-user-action=ignore)

pip_install() {
  local stamp=$1 constraints=$2
  TMP_DIR=$(mktemp -d)
  mkdir -p "$TMP_DIR/src"
  copy_source "$TMP_DIR/src"
  printf '%s' "$constraints" >"$TMP_DIR/constraints.txt"
  # Not '.[pi]': the `pi` extra only names picamera2, which here comes from apt through
  # --system-site-packages. With the extra, pip would fetch picamera2 from PyPI whenever it does not
  # recognise the apt copy as satisfying it, and that copy then needs python-prctl built from source
  # (libcap-dev, a compiler) and shadows the picamera2 that matches the installed libcamera.
  "$(p "$VENV")/bin/python" "${PIP_INSTALL[@]}" -c "$TMP_DIR/constraints.txt" "$TMP_DIR/src"
  printf '%s\n' "$stamp" >"$(p "$STAMP")"
  rm -rf -- "$TMP_DIR"
  TMP_DIR=""
}

venv() {
  local vpy
  vpy="$(p "$VENV")/bin/python"
  "$SYS_PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 11))' ||
    die "$SYS_PYTHON is older than Python 3.11; lanepilot needs 3.11+ (Raspberry Pi OS Bookworm or newer)"
  if [ ! -x "$vpy" ]; then
    act "create the venv $VENV (with system site packages, for apt's picamera2)" \
      "$SYS_PYTHON" -m venv --system-site-packages "$(p "$VENV")"
  elif ! grep -qE '^include-system-site-packages *= *true' "$(p "$VENV")/pyvenv.cfg" 2>/dev/null; then
    act "recreate the venv $VENV with system site packages (picamera2 comes from apt)" \
      "$SYS_PYTHON" -m venv --clear --system-site-packages "$(p "$VENV")"
  else
    ok "venv $VENV exists"
  fi

  local stamp constraints
  stamp=$(source_stamp)
  constraints=$(pip_constraints)
  if [ -f "$(p "$STAMP")" ] && [ "$(cat "$(p "$STAMP")")" = "$stamp" ]; then
    ok "lanepilot in $VENV is up to date with $REPO"
  else
    act_shown "install lanepilot from $REPO into $VENV (a clean copy of it)" \
      "$VENV/bin/python ${PIP_INSTALL[*]}${constraints:+ -c <($constraints)} $REPO" \
      pip_install "$stamp" "$constraints"
  fi
  if [ -x "$vpy" ] && [ "$HAS_CAMERA" = 1 ] && [ "$NO_PI_CAMERA" = 0 ] &&
    ! "$vpy" -c 'import picamera2' >/dev/null 2>&1; then
    warn "picamera2 does not import in $VENV (apt python3-picamera2 missing, or not a Raspberry Pi);" \
      "source = \"picamera\" will fail"
  fi

  local target="$VENV/bin/lanepilot" current
  current=$(readlink "$(p "$BIN_LINK")" 2>/dev/null || true)
  if [ "$current" = "$target" ]; then
    ok "$BIN_LINK -> $target"
  elif [ -e "$(p "$BIN_LINK")" ] || [ -L "$(p "$BIN_LINK")" ]; then
    warn "$BIN_LINK exists and is not ours (-> ${current:-a file}); left alone: use $target"
  else
    act_shown "put lanepilot on PATH" "ln -s $target $BIN_LINK" symlink "$target" "$(p "$BIN_LINK")"
  fi
}

symlink() {
  mkdir -p "$(dirname "$2")"
  ln -s "$1" "$2"
}

# Booted with systemd, as opposed to a chroot or an image being built (the test Debian maintainer scripts
# use); there daemon-reload and udevadm control have no daemon to talk to and fail.
systemd_running() { [ -d "$(p /run/systemd/system)" ]; }
udev_running() { [ -e "$(p /run/udev/control)" ]; }

# ---- files ----------------------------------------------------------------------------------------------

# install_file SRC DEST MODE: copy when the content or mode differs.
install_file() {
  local src=$1 dest=$2 mode=$3 path
  path=$(p "$dest")
  if [ -f "$path" ] && cmp -s "$src" "$path" && [ "$(stat -c %a "$path")" = "$mode" ]; then
    ok "$dest is up to date"
    return 1
  fi
  act "install $dest" install -D -m "$mode" "$src" "$path"
}

ensure_dir() {
  local dir=$1 mode=$2
  if [ -d "$(p "$dir")" ]; then
    ok "$dir exists"
  else
    act "create $dir" install -d -m "$mode" "$(p "$dir")"
  fi
}

config() {
  ensure_dir "$ETC_DIR" 755
  ensure_dir "$CERTS_DIR" 755
  if [ -e "$(p "$CONFIG")" ]; then
    ok "$CONFIG exists (kept as is; the example is $DEPLOY_DIR/lanepilot.toml.example)"
  else
    act "install the default config $CONFIG" install -m 644 "$DEPLOY_DIR/lanepilot.toml.example" "$(p "$CONFIG")"
  fi
  # Keys must be readable by the service (group lanepilot) and nobody else.
  local key mode group
  for key in "$(p "$CERTS_DIR")"/*.key; do
    [ -f "$key" ] || continue
    mode=$(stat -c %a "$key")
    group=$(stat -c %G "$key")
    if [ "${mode: -1}" != 0 ] || [ "$group" != "$SERVICE_USER" ]; then
      warn "${key#"$ROOT"} is mode $mode group $group; want 640 group $SERVICE_USER:" \
        "chgrp $SERVICE_USER ${key#"$ROOT"} && chmod 640 ${key#"$ROOT"}"
    fi
  done
}

udev_rule() {
  [ "$HAS_ARDUINO" = 1 ] || return 0
  if install_file "$DEPLOY_DIR/udev/99-lanepilot-arduino.rules" "$UDEV_RULE" 644; then
    if udev_running; then
      act "reload udev rules" udevadm control --reload-rules
      act "apply them to serial ports already plugged in" udevadm trigger --subsystem-match=tty --action=add
    else
      ok "udev is not running (a chroot or an image being built): the rule applies from the next boot"
    fi
  fi
}

# ---- the serial console ---------------------------------------------------------------------------------

# The kernel console and a login getty on the GPIO UART (serial0/ttyAMA0/ttyS0) would talk over an
# Arduino wired to that UART. Over USB (/dev/ttyACM0) they do not interfere, but freeing the UART keeps
# both wirings open. Only the first line of cmdline.txt counts; console=tty1 and the rest stay.
is_serial_console() {
  case "$1" in
    console=serial[0-9]* | console=ttyAMA[0-9]* | console=ttyS[0-9]*) return 0 ;;
    *) return 1 ;;
  esac
}

cmdline_file() {
  local f
  for f in /boot/firmware/cmdline.txt /boot/cmdline.txt; do
    # On Bookworm /boot/cmdline.txt may be a note pointing at /boot/firmware; the real one has root=.
    if [ -f "$(p "$f")" ] && grep -q 'root=' "$(p "$f")"; then
      printf '%s' "$f"
      return 0
    fi
  done
  return 1
}

strip_serial_console() {
  local path=$1 first tok toks=() kept=() tmp
  IFS= read -r first <"$path" || true
  read -r -a toks <<<"$first"
  for tok in "${toks[@]}"; do
    is_serial_console "$tok" || kept+=("$tok")
  done
  if [ ! -e "$path.lanepilot-orig" ]; then
    cp -p "$path" "$path.lanepilot-orig"
  fi
  tmp="$path.lanepilot-new"
  {
    printf '%s\n' "${kept[*]}"
    tail -n +2 "$path"
  } >"$tmp"
  mv -f "$tmp" "$path"
}

serial_console() {
  [ "$HAS_ARDUINO" = 1 ] || return 0
  local file first tok toks=() serial=()
  if ! file=$(cmdline_file); then
    warn "no cmdline.txt in /boot/firmware or /boot (not a Raspberry Pi?): serial console left alone"
    return 0
  fi
  IFS= read -r first <"$(p "$file")" || true
  read -r -a toks <<<"$first"
  for tok in "${toks[@]}"; do
    if is_serial_console "$tok"; then
      serial+=("$tok")
    fi
  done
  if [ "${#serial[@]}" = 0 ]; then
    ok "no serial console in $file"
    return 0
  fi
  REBOOT_NEEDED=1
  if [ -z "$ROOT" ] && command -v raspi-config >/dev/null; then
    act "free the serial console (takes effect after a reboot)" raspi-config nonint do_serial_cons 1
  else
    act_shown "free the serial console (original kept as $file.lanepilot-orig; takes effect after a reboot)" \
      "remove ${serial[*]} from $file" strip_serial_console "$(p "$file")"
  fi
}

# ---- systemd --------------------------------------------------------------------------------------------

unit() {
  local other systemctl=(systemctl)
  [ -n "$ROOT" ] && systemctl+=("--root=$ROOT")
  if install_file "$DEPLOY_DIR/systemd/$UNIT" "$UNIT_DIR/$UNIT" 644; then
    if systemd_running; then
      act "make systemd read the new unit" systemctl daemon-reload
    else
      ok "systemd is not running (a chroot or an image being built): the unit is read at the next boot"
    fi
  fi
  # One launcher per board: a board that changes role leaves its old unit disabled.
  for other in "${ALL_UNITS[@]}"; do
    [ "$other" = "$UNIT" ] && continue
    [ -f "$(p "$UNIT_DIR/$other")" ] || continue
    if [ "$("${systemctl[@]}" is-enabled "$other" 2>/dev/null || true)" = enabled ]; then
      act "disable $other (this board is now role $ROLE)" "${systemctl[@]}" disable "$other"
    fi
  done
  if [ "$("${systemctl[@]}" is-enabled "$UNIT" 2>/dev/null || true)" = enabled ]; then
    ok "$UNIT is enabled"
  else
    act "enable $UNIT at boot (not started now)" "${systemctl[@]}" enable "$UNIT"
  fi
}

# ---- the camera -----------------------------------------------------------------------------------------

camera_check() {
  [ "$HAS_CAMERA" = 1 ] || return 0
  # No Raspberry Pi camera stack (said once, at the apt step): its tools are missing too.
  [ "$NO_PI_CAMERA" = 0 ] || return 0
  local tool out
  if command -v rpicam-hello >/dev/null; then
    tool=rpicam-hello
  elif command -v libcamera-hello >/dev/null; then
    tool=libcamera-hello
  else
    warn "neither rpicam-hello nor libcamera-hello found (apt install rpicam-apps-lite): camera not checked"
    return 0
  fi
  out=$(timeout 30 "$tool" --list-cameras 2>&1 || true)
  if printf '%s' "$out" | grep -q 'Available cameras'; then
    ok "camera found: $(printf '%s\n' "$out" | grep -m1 -E '^[0-9]+ *:' || printf 'see %s --list-cameras' "$tool")"
  else
    warn "$tool --list-cameras found no camera: check the ribbon cable and camera_auto_detect=1 in config.txt"
  fi
}

main() {
  parse_args "$@"
  preflight
  apt_packages
  service_user
  venv
  config
  udev_rule
  serial_console
  unit
  camera_check
  local verb="done"
  [ "$DRY_RUN" = 1 ] && verb="dry run done"
  say "$verb: $CHANGES change(s), $WARNINGS warning(s)"
  if [ "$CHANGES" = 0 ]; then
    say "nothing to do: already installed"
  fi
  if [ "$REBOOT_NEEDED" = 1 ] && [ "$DRY_RUN" = 0 ]; then
    say "reboot to free the serial console: sudo reboot"
  fi
  if [ "$DRY_RUN" = 0 ]; then
    say "next: edit $CONFIG, then: sudo systemctl start $UNIT; journalctl -u $UNIT -f"
  fi
}

main "$@"
