#!/usr/bin/env bash
# What CI can check of the Crazyflie app without a crazyflie-firmware tree:
#
#   1. the attitude law (attitude-lqr) builds for the MCU target inside the
#      workspace;
#   2. the static library the firmware links (attitude-lqr-mcu) builds, and
#      exports flightstack_attitude_step (needs nm; skipped without one);
#   3. the C glue compiles with the host gcc against test/stubs/ (-fsyntax-only
#      of the header and of the controller, with the firmware's warnings as
#      errors);
#   4. the C glue's conventions test (test/test_conventions.c, fakes of the
#      Rust side) and its dispatch test (test/test_dispatch.c, linked with
#      the real Rust library built for the host: which law flies which
#      setpoint) pass on the host;
#   5. with arm-none-eabi-gcc present: the glue compiles with the firmware's
#      Cortex-M4F flags and links with the Rust library the way Kbuild does
#      (partial link, --whole-archive), then into an ELF against newlib-nano.
#
# It prints what it checked and what it skipped, and exits non-zero if any
# check failed. Scratch output goes to target/ in this folder (git-ignored).
set -u -o pipefail

APP_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
WORKSPACE=$(cd "$APP_DIR/../../.." && pwd)
MCU_CRATE=$(cd "$APP_DIR/../attitude-lqr-mcu" 2>/dev/null && pwd || echo "$APP_DIR/../attitude-lqr-mcu")
RUST_TARGET=thumbv7em-none-eabihf
CARGO_TARGET_DIR_APP="$APP_DIR/target"
STATICLIB="$CARGO_TARGET_DIR_APP/$RUST_TARGET/release/libattitude_lqr_mcu.a"
SCRATCH="$CARGO_TARGET_DIR_APP/build-check"
mkdir -p "$SCRATCH"

checked=()
skipped=()
failed=()

ok()   { checked+=("$1"); echo "ok:      $1"; }
skip() { skipped+=("$1"); echo "skipped: $1"; }
fail() { failed+=("$1"); echo "FAILED:  $1"; }

# Runs a command, its output into a log; on failure shows the log's tail.
run() {
  local log="$SCRATCH/$1.log"
  shift
  echo "  \$ $*" >"$log"
  if "$@" >>"$log" 2>&1; then
    return 0
  fi
  echo "  --- last lines of $log:"
  tail -n 25 "$log" | sed 's/^/  | /'
  return 1
}

# Builds the glue with test/test_NAME.c (what it links with: the further
# arguments) on the host and runs it; $2 says what stands in for the Rust side.
host_test() {
  local name="$1" with="$2"
  shift 2
  local binary="$SCRATCH/test_$name"
  if run "$name-build" gcc "${WARN_FLAGS[@]}" "${STUB_FLAGS[@]}" -o "$binary" "$APP_DIR/src/flightstack_controller.c" "$@"; then
    if "$binary" >"$binary.log" 2>&1; then
      ok "$name test: $(tail -n 1 "$binary.log") (test/test_$name.c, $with)"
    else
      sed 's/^/  | /' "$binary.log"
      fail "$name test failed (test/test_$name.c)"
    fi
  else
    fail "test/test_$name.c does not build"
  fi
}

# Host and cross compiler flags: the firmware compiles C with -Wall
# -Wmissing-braces -Wdouble-promotion -std=gnu11 and, in release builds,
# -Werror (Makefile, tools/kbuild/Makefile.kbuild). CONFIG_CONTROLLER_OOT comes
# from app-config through autoconf.h, here test/stubs/autoconf.h; with
# -Wmissing-declarations a glue that includes controller.h before the config
# (its hooks then undeclared) fails here as it would fail silently there.
WARN_FLAGS=(-std=gnu11 -Wall -Wextra -Wmissing-braces -Wdouble-promotion -Wmissing-declarations -Werror)
STUB_FLAGS=(-I"$APP_DIR/test/stubs" -I"$APP_DIR/src")
HOST_STATICLIB="$CARGO_TARGET_DIR_APP/release/libattitude_lqr_mcu.a"

echo "== flightstack Crazyflie app: build check (no firmware tree needed)"
echo "   app:       $APP_DIR"
echo "   workspace: $WORKSPACE"

# --- 1 and 2: the Rust side ----------------------------------------------------
have_target=1
if command -v rustup >/dev/null 2>&1; then
  if ! rustup target list --installed 2>/dev/null | grep -qx "$RUST_TARGET"; then
    have_target=0
    fail "Rust target $RUST_TARGET is not installed (rustup target add $RUST_TARGET)"
  fi
fi

if ! command -v cargo >/dev/null 2>&1; then
  fail "cargo not found: cannot build the attitude law"
elif [ "$have_target" = 1 ]; then
  if run cargo-law bash -c "cd '$WORKSPACE' && cargo build --release --target $RUST_TARGET -p attitude-lqr"; then
    ok "attitude-lqr builds for $RUST_TARGET (cargo build --release --target $RUST_TARGET -p attitude-lqr, workspace root)"
  else
    fail "attitude-lqr does not build for $RUST_TARGET"
  fi

  if [ ! -f "$MCU_CRATE/Cargo.toml" ]; then
    fail "the MCU static library crate is missing: $MCU_CRATE/Cargo.toml"
  elif run cargo-staticlib cargo build --release --target "$RUST_TARGET" \
      --manifest-path "$MCU_CRATE/Cargo.toml" --target-dir "$CARGO_TARGET_DIR_APP"; then
    if [ -f "$STATICLIB" ]; then
      ok "the firmware's static library builds: ${STATICLIB#"$APP_DIR"/}"
    else
      fail "cargo succeeded but $STATICLIB does not exist"
    fi
  else
    fail "the MCU static library (attitude-lqr-mcu) does not build"
  fi
fi

if [ -f "$STATICLIB" ]; then
  nm_used=""
  for nm_tool in arm-none-eabi-nm llvm-nm nm; do
    command -v "$nm_tool" >/dev/null 2>&1 || continue
    # Some nm builds choke on Rust objects (plugins); try the next one then.
    if "$nm_tool" -g --defined-only "$STATICLIB" >"$SCRATCH/staticlib.nm" 2>"$SCRATCH/staticlib.nm.err"; then
      nm_used=$nm_tool
      break
    fi
  done
  if [ -z "$nm_used" ]; then
    skip "symbol check of the static library: no working nm (arm-none-eabi-nm, llvm-nm or nm)"
  else
    for symbol in flightstack_attitude_step flightstack_setpoint_law; do
      defs=$(awk -v s="$symbol" '$2 == "T" && $3 == s' "$SCRATCH/staticlib.nm" | wc -l)
      if [ "$defs" -eq 1 ]; then
        ok "the static library exports $symbol (T, once; $nm_used)"
      else
        fail "$symbol is defined $defs times as a global text symbol in the static library ($nm_used)"
      fi
    done
  fi
fi

# --- 3 and 4: the C glue on the host -------------------------------------------
if command -v gcc >/dev/null 2>&1; then
  if run header-syntax gcc -fsyntax-only -x c "${WARN_FLAGS[@]}" "$APP_DIR/src/flightstack_attitude.h"; then
    ok "src/flightstack_attitude.h compiles on its own (host gcc -fsyntax-only)"
  else
    fail "src/flightstack_attitude.h does not compile on its own"
  fi
  if run glue-syntax gcc -fsyntax-only "${WARN_FLAGS[@]}" "${STUB_FLAGS[@]}" "$APP_DIR/src/flightstack_controller.c"; then
    ok "src/flightstack_controller.c compiles against test/stubs (host gcc -fsyntax-only, warnings as errors)"
  else
    fail "src/flightstack_controller.c does not compile against test/stubs"
  fi
  host_test conventions "fake law" "$APP_DIR/test/test_conventions.c" -lm
  if ! command -v cargo >/dev/null 2>&1; then
    fail "dispatch test: cargo not found to build the Rust library for the host"
  elif run cargo-host-staticlib cargo build --release --manifest-path "$MCU_CRATE/Cargo.toml" \
      --target-dir "$CARGO_TARGET_DIR_APP"; then
    host_test dispatch "the real Rust decision and law" "$APP_DIR/test/test_dispatch.c" "$HOST_STATICLIB" -lm -lpthread -ldl
  else
    fail "the host build of attitude-lqr-mcu (for test/test_dispatch.c) failed"
  fi
else
  skip "host C checks: gcc not found"
fi

# --- 5: cross-compile and trial link for the Crazyflie's Cortex-M4F -------------
if command -v arm-none-eabi-gcc >/dev/null 2>&1 && [ -f "$STATICLIB" ]; then
  CPU_FLAGS=(-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16)
  CROSS_CFLAGS=("${CPU_FLAGS[@]}" -Os -fno-math-errno -fno-strict-aliasing -ffunction-sections -fdata-sections "${WARN_FLAGS[@]}" "${STUB_FLAGS[@]}")
  LINK_SPECS=(--specs=nosys.specs --specs=nano.specs "${CPU_FLAGS[@]}")
  x="$SCRATCH/cross"
  mkdir -p "$x"
  if run cross-cc arm-none-eabi-gcc "${CROSS_CFLAGS[@]}" -c -o "$x/flightstack_controller.o" "$APP_DIR/src/flightstack_controller.c" \
    && run cross-cc-main arm-none-eabi-gcc "${CROSS_CFLAGS[@]}" -c -o "$x/link_main.o" "$APP_DIR/test/link_main.c" \
    && cp "$STATICLIB" "$x/flightstack_attitude_lqr.o" \
    && run cross-ld-src arm-none-eabi-gcc "${LINK_SPECS[@]}" -r -o "$x/src-built-in.o" "$x/flightstack_controller.o" \
    && run cross-ld-app arm-none-eabi-gcc "${LINK_SPECS[@]}" -Wl,--whole-archive -z noexecstack -r -o "$x/built-in.o" "$x/src-built-in.o" "$x/flightstack_attitude_lqr.o" \
    && run cross-ld-elf arm-none-eabi-gcc "${LINK_SPECS[@]}" -Wl,--gc-sections -o "$x/link-check.elf" "$x/link_main.o" "$x/built-in.o" -lm; then
    if arm-none-eabi-nm "$x/link-check.elf" 2>/dev/null | grep -q ' T flightstack_attitude_step$' \
      && arm-none-eabi-nm "$x/link-check.elf" 2>/dev/null | grep -q ' T controllerOutOfTree$'; then
      ok "Cortex-M4F: glue compiles with the firmware's flags and links with the Rust library as Kbuild does (arm-none-eabi-gcc, newlib-nano)"
    else
      fail "Cortex-M4F trial link: the ELF lacks flightstack_attitude_step or controllerOutOfTree"
    fi
  else
    fail "Cortex-M4F compile or trial link failed (see $SCRATCH/cross-*.log)"
  fi
elif [ -f "$STATICLIB" ]; then
  skip "Cortex-M4F compile and trial link: arm-none-eabi-gcc not found"
else
  skip "Cortex-M4F compile and trial link: no static library"
fi

skip "the firmware build itself (make, needs a crazyflie-firmware checkout; see README.md)"

echo "== checked: ${#checked[@]}, skipped: ${#skipped[@]}, failed: ${#failed[@]}"
if [ "${#failed[@]}" -gt 0 ]; then
  for f in "${failed[@]}"; do echo "   failed: $f"; done
  exit 1
fi
exit 0
