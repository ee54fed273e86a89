#!/usr/bin/env bash
# Sweep throughput and memory: 1,000 runs of estimate-climb with the
# analytic contact and the EKF (no plots) on 1 and 2 jobs, and the peak RSS for
# N = 100 and N = 1,000. Needs GNU time (/usr/bin/time) and awk. Run it on a quiet
# machine: other load changes the figures.
#
#   cargo build --release && bash docs/sweep-throughput.sh
set -euo pipefail
KRESLING=${KRESLING:-target/release/kresling}
SCENE=${SCENE:-scenes/estimate-climb.toml}
ESTIMATORS=${ESTIMATORS:-ekf}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

measure() { # seeds jobs -> "wall_s cpu_s rss_kib"
    /usr/bin/time -f '%e %U %S %M' -o "$OUT/time" \
        "$KRESLING" sweep "$SCENE" --contact analytic --estimators "$ESTIMATORS" --seeds "$1" --jobs "$2" \
        --out "$OUT/s$1-j$2" --no-plots --quiet > /dev/null
    read -r wall user sys rss < "$OUT/time"
    echo "$wall $(awk "BEGIN{print $user + $sys}") $rss"
}

echo "load average: $(cut -d' ' -f1-3 /proc/loadavg), cores: $(nproc)"
read -r w1 c1 r1 <<< "$(measure 1000 1)"
read -r w2 c2 r2 <<< "$(measure 1000 2)"
cmp "$OUT/s1000-j1/sweep.csv" "$OUT/s1000-j2/sweep.csv" && echo "sweep.csv identical for 1 and 2 jobs"
printf '1 job : %6.1f runs/s (%s s wall, %s s CPU), peak RSS %s KiB\n' "$(awk "BEGIN{print 1000 / $w1}")" "$w1" "$c1" "$r1"
printf '2 jobs: %6.1f runs/s (%s s wall, %s s CPU), peak RSS %s KiB\n' "$(awk "BEGIN{print 1000 / $w2}")" "$w2" "$c2" "$r2"
printf 'speed-up with 2 jobs: %.2fx\n' "$(awk "BEGIN{print $w1 / $w2}")"
read -r _ _ r100 <<< "$(measure 100 2)"
echo "peak RSS, 2 jobs: N = 100: $r100 KiB, N = 1000: $r2 KiB"
