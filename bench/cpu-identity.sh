#!/usr/bin/env bash
# The same bakes on other CPUs: runs the release binary natively and under QEMU's user-mode
# emulator as CPUs this machine is not (`-cpu max`: AVX2 + FMA without AVX-512, `EPYC-Milan`:
# Zen 3's AVX2 with its cache sizes, `Nehalem`: no AVX at all), and compares the outputs byte
# for byte. It checks what unit tests cannot: that the whole process (our own AVX-512, AVX2
# and portable kernels, and the libraries that pick SIMD kernels at run time, such as faer in
# the UV unwrapper) gives the same result whatever CPU runs it.
#
# Usage: bench/cpu-identity.sh [MESH...]   (default: cow, fandisk, teapot); exit 1 if an
# AVX2 CPU's output differs from the native one.
# Needs qemu-x86_64 (Debian: `apt-get install qemu-user`); emulation is 20–50x slower than
# the machine, so stanford-bunny takes about three minutes per emulated CPU (the default three
# about ten seconds each).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v qemu-x86_64 >/dev/null || {
    echo "qemu-x86_64 not found: apt-get install qemu-user" >&2
    exit 2
}
cargo build --release --quiet -p obscura-cli
bin=$PWD/target/release/obscura
out=target/cpu-identity
mkdir -p "$out"
meshes=("$@")
[ ${#meshes[@]} -gt 0 ] || meshes=(cow fandisk teapot)
status=0
for m in "${meshes[@]}"; do
    f=data/meshes/$m.obj
    for cpu in native max EPYC-Milan Nehalem; do
        run=()
        [ "$cpu" = native ] || run=(qemu-x86_64 -cpu "$cpu")
        # A texture bake over a new atlas (the unwrapper, the texel bake) and a per-vertex bake
        # (the default method, the ray tracer's kernels).
        "${run[@]}" "$bin" bake "$f" -o "$out/$m-$cpu.obj" --texture 1024 --quiet 2>/dev/null
        "${run[@]}" "$bin" bake "$f" --raw "$out/$m-$cpu.f32" --quiet 2>/dev/null
    done
    for cpu in max EPYC-Milan Nehalem; do
        for suffix in .obj _ao.png .f32; do
            a=$out/$m-native$suffix
            b=$out/$m-$cpu$suffix
            if cmp -s "$a" "$b"; then
                echo "$m $cpu $suffix: identical"
            else
                echo "$m $cpu $suffix: DIFFERENT ($(cmp -l "$a" "$b" | wc -l) bytes differ)"
                # Every machine we support has AVX2 + FMA: a difference there fails the check.
                # Without AVX2 (Nehalem) faer's scalar kernels round a few UVs differently
                # (docs/atlas-transfer.md "The direct solver"): reported, not failed.
                [ "$cpu" = Nehalem ] || status=1
            fi
        done
    done
done
exit $status
