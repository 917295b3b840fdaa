#!/bin/bash
# Usage: cargo build --release && OUT=/tmp/scale bash docs/scale.sh  (results in $OUT/results.txt)
# Runs for hours on a loaded 2-core machine; each line of results.txt: label, exit code,
# wall seconds, peak RSS in KB, load average at the start.
# Scale figures for docs/scale.md: seconds (wall) and peak RSS of `obscura bake` on 2 threads.
B=${OBSCURA:-target/release/obscura}
mkdir -p ${OUT:-/tmp/scale}; B=$(realpath $B); cd ${OUT:-/tmp/scale}
t() { # label, command...
  local label=$1; shift
  local load=$(cut -d' ' -f1 /proc/loadavg)
  /usr/bin/time -f "%e %M" -o ${OUT:-/tmp/scale}/time.tmp "$@" -q > /dev/null 2>${OUT:-/tmp/scale}/err.tmp
  local rc=$?
  echo "$label rc=$rc $(cat ${OUT:-/tmp/scale}/time.tmp | tail -1) load=$load" | tee -a ${OUT:-/tmp/scale}/results.txt
}
tiles8() { # label, input, flags...
  local label=$1 input=$2; shift 2
  local total=0 maxmem=0 load=$(cut -d' ' -f1 /proc/loadavg)
  local per=""
  for k in 0 1 2 3 4 5 6 7; do
    /usr/bin/time -f "%e %M" -o ${OUT:-/tmp/scale}/time.tmp $B bake $input "$@" --threads 2 --tile $k/8 --part ${OUT:-/tmp/scale}/p$k.part -q 2>${OUT:-/tmp/scale}/err.tmp
    read s m < <(tail -1 ${OUT:-/tmp/scale}/time.tmp); per="$per $s/$((m/1024))MB"
    total=$(echo "$total + $s" | bc); [ $m -gt $maxmem ] && maxmem=$m
  done
  /usr/bin/time -f "%e %M" -o ${OUT:-/tmp/scale}/time.tmp $B merge $input ${OUT:-/tmp/scale}/p?.part --raw ${OUT:-/tmp/scale}/merged.f32 -q
  echo "$label tiles8 total=$total s max_peak=${maxmem} KB merge=$(tail -1 ${OUT:-/tmp/scale}/time.tmp) per:$per load=$load" | tee -a ${OUT:-/tmp/scale}/results.txt
}
chunks8() { # label, input
  local label=$1 input=$2
  local load=$(cut -d' ' -f1 /proc/loadavg)
  rm -rf ${OUT:-/tmp/scale}/chunks
  /usr/bin/time -f "%e %M" -o ${OUT:-/tmp/scale}/time.tmp $B tile $input --tiles 8 -o ${OUT:-/tmp/scale}/chunks -q
  local pre=$(tail -1 ${OUT:-/tmp/scale}/time.tmp)
  local total=0 maxmem=0 per=""
  for k in 0 1 2 3 4 5 6 7; do
    /usr/bin/time -f "%e %M" -o ${OUT:-/tmp/scale}/time.tmp $B bake ${OUT:-/tmp/scale}/chunks/tile-$k-of-8.chunk --threads 2 --part ${OUT:-/tmp/scale}/c$k.part -q 2>${OUT:-/tmp/scale}/err.tmp
    read s m < <(tail -1 ${OUT:-/tmp/scale}/time.tmp); per="$per $s/$((m/1024))MB"
    total=$(echo "$total + $s" | bc); [ $m -gt $maxmem ] && maxmem=$m
  done
  echo "$label chunks8 prepass=[$pre] total=$total s max_peak=${maxmem} KB per:$per load=$load" | tee -a ${OUT:-/tmp/scale}/results.txt
}
for scene in synthetic terrain; do
  for n in 1000000 4000000; do
    t "$scene:$n balanced" $B bake $scene:$n --preset balanced --threads 2 --raw ${OUT:-/tmp/scale}/w.f32
    t "$scene:$n hierarchy" $B bake $scene:$n --method hierarchy --threads 2
  done
  t "$scene:1000000 paper" $B bake $scene:1000000 --preset paper --threads 2
done
chunks8 "terrain:1000000 balanced" terrain:1000000
tiles8 "terrain:1000000 hierarchy" terrain:1000000 --method hierarchy
tiles8 "terrain:1000000 paper" terrain:1000000 --preset paper
chunks8 "synthetic:1000000 balanced" synthetic:1000000
chunks8 "terrain:4000000 balanced" terrain:4000000
for n in 10000000; do
  t "terrain:$n hierarchy" $B bake terrain:$n --method hierarchy --threads 2
  t "terrain:$n balanced" $B bake terrain:$n --preset balanced --threads 2
  chunks8 "terrain:$n balanced" terrain:$n
done
echo DONE >> ${OUT:-/tmp/scale}/results.txt
