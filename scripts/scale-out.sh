#!/usr/bin/env bash
# Scale-out check: runs the two shipped scale-out scripts for real and proves
# that their merged sweep is the single-machine sweep, byte for byte.
#
#   scripts/scale-out.sh [BIN]      BIN defaults to target/release/kresling
#
# 1. Installs what is missing (GNU parallel, Slurm, munge) with apt-get.
# 2. Starts a one-node Slurm cluster on this machine: munged (unless one
#    already answers), slurmctld and slurmd with a throw-away slurm.conf,
#    state and spool in a temp dir (SLURM_CONF points there; /etc/slurm is
#    not touched).
# 3. Runs one small sweep three ways: `kresling sweep` unsharded,
#    docs/gnu-parallel.sh, and docs/slurm-sweep.sh (an array of shards plus
#    the afterok merge job), and `cmp`s the merged sweep.csv and sweep.json
#    with the unsharded ones.
# An EXIT trap cancels the jobs, stops the daemons this script started and
# removes the temp dir, pass or fail. Needs root (apt-get, munged, slurmd).
# The wall time of each phase is printed at the end.
#
# SCALE_OUT_TIMEOUT (seconds, default 120) bounds the wait for the Slurm jobs;
# SCALE_OUT_KEEP=1 keeps the temp dir (outputs, logs, slurm.conf).
set -euo pipefail
PATH="$PATH:/usr/sbin:/sbin" # munged, slurmctld, slurmd

bin="${1:-target/release/kresling}"
[[ "$bin" == /* ]] || bin="$PWD/$bin"
cd "$(dirname "$0")/.."
repo="$PWD"
test -x "$bin" || { echo "scale-out: no kresling binary at $bin (cargo build --release)" >&2; exit 2; }
timeout="${SCALE_OUT_TIMEOUT:-120}"

# The sweep: 8 seeds x 3 pipe radii = 24 runs in 4 shards. The radius makes
# the rows differ (on this scene the seed alone does not), so a merge that
# put rows in the wrong order would show. The scene path is absolute and
# the same in all three runs (sweep.json records it), because the Slurm jobs
# are submitted from a temp dir, where their slurm-*.out logs land.
scene="$repo/scenes/climb-straight.toml"
seeds=8
shards=4
flags="--vary pipe.radius=0.025..0.03:3 --contact analytic"

say() { echo "scale-out: $*"; }
die() { echo "scale-out: FAIL: $*" >&2; exit 1; }

# --- phase timing --------------------------------------------------------
now_us() { echo "${EPOCHREALTIME//[.,]/}"; }
t_start=$(now_us)
phase_names=()
phase_us=()
phase_name=""
phase_t0=$t_start
phase() { # end the running phase (if any) and start the one named $1
  local t
  t=$(now_us)
  if [[ -n "$phase_name" ]]; then
    phase_names+=("$phase_name")
    phase_us+=($((t - phase_t0)))
  fi
  phase_name="$1"
  phase_t0=$t
}
secs() { printf '%d.%01d' $(($1 / 1000000)) $(($1 % 1000000 / 100000)); }
report_times() {
  local i
  echo "scale-out: wall time per phase (s):"
  for i in "${!phase_names[@]}"; do
    printf '  %-24s %8s\n' "${phase_names[$i]}" "$(secs "${phase_us[$i]}")"
  done
  printf '  %-24s %8s\n' total "$(secs $(($(now_us) - t_start)))"
}

# --- cleanup ---------------------------------------------------------------
work=""
munged_pid=""
slurmctld_pid=""
slurmd_pid=""
stop_pid() { # stop_pid NAME PID: TERM, up to 10 s, then KILL; reap it
  local name=$1 pid=$2 i
  [[ -n "$pid" ]] && kill -0 "$pid" 2>/dev/null || return 0
  kill -TERM "$pid" 2>/dev/null
  for i in $(seq 1 100); do
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  if kill -0 "$pid" 2>/dev/null; then
    echo "scale-out: $name (pid $pid) ignored SIGTERM, killing it" >&2
    kill -KILL "$pid" 2>/dev/null
  fi
  wait "$pid" 2>/dev/null
  return 0
}
cleanup() {
  local rc=$? i
  set +e
  trap - EXIT INT TERM
  phase "stop cluster"
  if [[ -n "$slurmctld_pid" ]]; then
    # every job in this private cluster is ours
    scancel --user="$(id -un)" 2>/dev/null
    for i in $(seq 1 100); do
      [[ -z "$(squeue -h -o %i 2>/dev/null)" ]] && break
      sleep 0.1
    done
  fi
  stop_pid slurmd "$slurmd_pid"
  stop_pid slurmctld "$slurmctld_pid"
  stop_pid munged "$munged_pid"
  if [[ -n "$work" && -n "${SCALE_OUT_KEEP:-}" ]]; then
    say "kept $work (SCALE_OUT_KEEP)"
  elif [[ -n "$work" ]]; then
    rm -rf "$work"
  fi
  phase ""
  report_times
  if [[ $rc -eq 0 ]]; then say "PASS"; else say "FAILED (exit $rc)"; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

[[ $EUID -eq 0 ]] || die "needs root (apt-get, munged, slurmd)"
work="$(mktemp -d -t kresling-scale-out.XXXXXX)"
mkdir -p "$work/logs"
# run_logged NAME CMD...: CMD's output to $work/logs/NAME.log, shown on failure
run_logged() {
  local name=$1
  shift
  if ! "$@" >"$work/logs/$name.log" 2>&1; then
    echo "scale-out: '$*' failed; its output:" >&2
    cat "$work/logs/$name.log" >&2
    die "$name"
  fi
}

# --- 1. install ------------------------------------------------------------
phase install
have() { local c; for c in "$@"; do command -v "$c" >/dev/null 2>&1 || return 1; done; }
need=()
# (moreutils has a different `parallel`)
parallel --version 2>/dev/null | grep -q 'GNU parallel' || need+=(parallel)
have munged munge unmunge || need+=(munge)
have slurmctld slurmd sbatch squeue sinfo scontrol scancel || need+=(slurm-wlm)
if [[ ${#need[@]} -gt 0 ]]; then
  say "installing ${need[*]}"
  apt_install() {
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      -o DPkg::Lock::Timeout=120 "${need[@]}"
  }
  if ! apt_install >"$work/logs/apt.log" 2>&1; then
    say "apt-get install failed; apt-get update and again"
    run_logged apt-update apt-get update -o DPkg::Lock::Timeout=120
    run_logged apt apt_install
  fi
  parallel --version 2>/dev/null | grep -q 'GNU parallel' || die "GNU parallel is not the 'parallel' on PATH"
  have munged munge unmunge slurmctld slurmd sbatch squeue sinfo scontrol scancel \
    || die "installed ${need[*]}, but a command is still missing"
else
  say "parallel, munge and slurm already installed"
fi

# --- 2. the cluster ---------------------------------------------------------
phase "start munged"
munge_ok() { munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; }
if munge_ok; then
  say "munged already running (not started here, left running)"
else
  install -d -o munge -g munge -m 0700 /etc/munge /var/log/munge
  install -d -o munge -g munge -m 0711 /var/lib/munge
  install -d -o munge -g munge -m 0755 /run/munge
  key=/etc/munge/munge.key
  if [[ ! -s "$key" ]]; then
    say "creating $key"
    if command -v mungekey >/dev/null 2>&1; then
      mungekey --create --keyfile="$key"
    else
      dd if=/dev/urandom of="$key" bs=1024 count=1 status=none
    fi
  fi
  chown munge:munge "$key"
  chmod 0600 "$key"
  # setpriv execs munged, so $! is munged's own pid
  setpriv --reuid=munge --regid=munge --init-groups \
    /usr/sbin/munged --foreground >"$work/logs/munged.log" 2>&1 &
  munged_pid=$!
  for _ in $(seq 1 100); do
    munge_ok && break
    kill -0 "$munged_pid" 2>/dev/null || break
    sleep 0.1
  done
  munge_ok || { cat "$work/logs/munged.log" >&2; die "munged did not start"; }
fi

phase "start slurm"
host="$(hostname -s)"
cpus="$(nproc)"
# a little under MemTotal: a node configured with more than slurmd finds is drained
mem_mb="$(awk '/^MemTotal:/ { print int($2 / 1024 * 0.9) }' /proc/meminfo)"
port_busy() { (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
# the first free pair from Slurm's default ports up (another cluster may run here)
port=6817
while port_busy "$port" || port_busy $((port + 1)); do
  port=$((port + 10))
  [[ $port -lt 7000 ]] || die "no free port pair for slurmctld/slurmd in 6817..7000"
done
sl="$work/slurm"
mkdir -p "$sl/state" "$sl/spool" "$sl/submit"
cat >"$sl/slurm.conf" <<EOF
# single-node test cluster written by scripts/scale-out.sh
ClusterName=kresling-scale-out
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
StateSaveLocation=$sl/state
SlurmdSpoolDir=$sl/spool
SlurmctldPidFile=$sl/slurmctld.pid
SlurmdPidFile=$sl/slurmd.pid
SlurmctldLogFile=$sl/slurmctld.log
SlurmdLogFile=$sl/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
MailProg=/bin/true
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
KillWait=5
# a merge whose shards failed is cancelled instead of waiting forever
DependencyParameters=kill_invalid_depend
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=scale-out Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
# no Slurm settings from the caller (e.g. when CI itself runs in a Slurm job)
unset "${!SBATCH_@}" "${!SLURM_@}"
export SLURM_CONF="$sl/slurm.conf"
slurm_dump() { # what went wrong, on stderr
  {
    echo "---- sinfo / squeue / scontrol show job"
    sinfo 2>&1
    squeue 2>&1
    scontrol show job 2>&1
    for f in "$sl/slurmctld.log" "$sl/slurmd.log" "$sl"/submit/slurm-*.out; do
      [[ -f "$f" ]] || continue
      echo "---- $f (last 60 lines)"
      tail -n 60 "$f"
    done
  } >&2
}
slurmctld -D >"$work/logs/slurmctld.out" 2>&1 &
slurmctld_pid=$!
slurmd -D -N "$host" >"$work/logs/slurmd.out" 2>&1 &
slurmd_pid=$!
state=""
for _ in $(seq 1 300); do
  state="$(sinfo -h -N -n "$host" -o %t 2>/dev/null || true)"
  [[ "$state" == idle ]] && break
  kill -0 "$slurmctld_pid" 2>/dev/null || break
  kill -0 "$slurmd_pid" 2>/dev/null || break
  sleep 0.1
done
if [[ "$state" != idle ]]; then
  cat "$work/logs/slurmctld.out" "$work/logs/slurmd.out" >&2
  slurm_dump
  die "node $host not idle after 30 s (state '${state}')"
fi
say "slurm up: node $host idle ($cpus CPUs, ports $port/$((port + 1)))"

# --- 3. the sweep, three ways ------------------------------------------------
phase "sweep unsharded"
# shellcheck disable=SC2086  # flags is a list of flags
run_logged single "$bin" sweep "$scene" --seeds "$seeds" $flags --no-plots --quiet \
  --out "$work/single"

phase "sweep gnu-parallel"
run_logged parallel env OUT="$work/parallel" KRESLING="$bin" FLAGS="$flags" \
  bash "$repo/docs/gnu-parallel.sh" "$scene" "$seeds" "$shards"

phase "sweep slurm"
# A 2-core node cannot give the script's default --cpus-per-task=4: one CPU
# per shard task here (the #SBATCH defaults stay what users see).
(
  cd "$sl/submit"
  env SCENE="$scene" SEEDS="$seeds" SHARDS="$shards" \
    OUT="$work/slurm-out" FLAGS="$flags" KRESLING="$bin" \
    SBATCH_FLAGS="--cpus-per-task=1" bash "$repo/docs/slurm-sweep.sh"
) >"$work/logs/submit.log" 2>&1 || { cat "$work/logs/submit.log" >&2; slurm_dump; die "docs/slurm-sweep.sh did not submit"; }
array_id="$(sed -n 's/^submitted array job \([0-9][0-9]*\).*/\1/p' "$work/logs/submit.log")"
merge_id="$(sed -n 's/^Submitted batch job \([0-9][0-9]*\)$/\1/p' "$work/logs/submit.log")"
[[ -n "$array_id" && -n "$merge_id" ]] || { cat "$work/logs/submit.log" >&2; die "no job ids in docs/slurm-sweep.sh's output"; }
say "submitted array job $array_id ($shards shards) and merge job $merge_id"
job_field() { # job_field JOB FIELD: e.g. JobState, Reason (first line: the job itself)
  scontrol -o show job "$1" 2>/dev/null | sed -n "s/.* $2=\([^ ]*\).*/\1/p" | head -n 1
}
# the shard tasks that have not COMPLETED, as "TASK STATE" lines
shards_not_done() {
  scontrol -o show job "$array_id" 2>/dev/null \
    | sed -n 's/.* ArrayTaskId=\([^ ]*\) .* JobState=\([A-Z_]*\) .*/\1 \2/p' | grep -v ' COMPLETED$' || true
}
deadline=$((SECONDS + timeout))
while :; do
  st="$(job_field "$merge_id" JobState)"
  case "$st" in
    COMPLETED) break ;;
    PENDING | RUNNING | CONFIGURING | COMPLETING | "") ;;
    *)
      slurm_dump
      die "merge job $merge_id ended $st ($(job_field "$merge_id" Reason)); shard tasks not COMPLETED: $(shards_not_done | tr '\n' ' ')"
      ;;
  esac
  if [[ $SECONDS -ge $deadline ]]; then
    slurm_dump
    die "merge job $merge_id not done after $timeout s (state ${st:-unknown})"
  fi
  sleep 0.5
done
# every shard task must have completed too (afterok says so; check anyway)
bad="$(shards_not_done)"
[[ -z "$bad" ]] || { slurm_dump; die "shard tasks not COMPLETED: $bad"; }

phase compare
fail=0
for way in parallel slurm; do
  case $way in
    parallel) merged="$work/parallel/merged" ;;
    slurm) merged="$work/slurm-out/merged" ;;
  esac
  for f in sweep.csv sweep.json; do
    if [[ ! -f "$merged/$f" ]]; then
      echo "scale-out: $way: no merged $f in $merged" >&2
      fail=1
    elif ! cmp "$work/single/$f" "$merged/$f" >&2; then
      echo "scale-out: $way: merged $f differs from the unsharded sweep's:" >&2
      diff "$work/single/$f" "$merged/$f" | head -n 20 >&2 || true
      fail=1
    fi
  done
done
[[ $fail -eq 0 ]] || die "a merged sweep is not byte-identical to the unsharded one"
rows=$(($(wc -l <"$work/single/sweep.csv") - 1))
[[ $rows -eq $((seeds * 3)) ]] || die "the unsharded sweep has $rows rows, not $((seeds * 3))"
say "gnu-parallel and slurm ($shards shards each): sweep.csv ($rows runs) and sweep.json byte-identical to the unsharded sweep"
