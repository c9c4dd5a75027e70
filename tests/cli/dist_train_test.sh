#!/usr/bin/env bash
# motion train, data-parallel on loopback (docs/distributed.md): 2 ranks at batch B/2 end with
# the weights of 1 process at batch B (float32, 1e-5 relative) for the FNN regressor, an LSTM
# regressor, the CCCAE and the double DCCCAE (their CCA terms over the all-gathered views) and
# the post-filter autoencoder, and clearly not with
# those of 1 process at batch B/2; a torchrun --no_python launch (one node of 2 processes, and
# two launches of one node each, --nnodes 2, as two machines start it) equals the flags launch
# byte for byte; a killed rank stops the other within the timeout, naming it; a rank with another
# configuration is refused by name; --resume of a 2-rank run equals the uninterrupted run, and
# resuming with another world size is refused.
set -euo pipefail
: "${MOTION:?}" "${MOTION_PYTHON:?}" "${MOTION_SCRATCH:?}" "${MOTION_SOURCE_DIR:?}"
rm -rf "$MOTION_SCRATCH"
mkdir -p "$MOTION_SCRATCH"
cd "$MOTION_SCRATCH"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
need numpy "$MOTION_PYTHON" -c "import numpy"
need python3-torch "$MOTION_PYTHON" -c "import torch"
TORCHRUN=/usr/bin/torchrun
export OMP_NUM_THREADS=1

"$MOTION_PYTHON" - <<'PY'
import numpy as np
rng = np.random.default_rng(7)
for name, n in (("train", 960), ("valid", 200)):
    x = rng.standard_normal((n, 8))
    y = np.stack([x[:, 0] - 0.5 * x[:, 1], np.tanh(x[:, 2]), 0.3 * x[:, 3] * x[:, 4]], 1)
    y += 0.05 * rng.standard_normal(y.shape)
    np.save(f"{name}_x.npy", x)
    np.save(f"{name}_y.npy", y)
    # Unequal loss frames per sequence chunk, so that the ranks' shares of a batch differ.
    np.save(f"{name}_mask.npy", ((np.arange(n) * 7) % 11 > 2).astype(np.float64))
PY
data='data:
  train: [{features: train_x.npy, motion: train_y.npy, mask: train_mask.npy}]
  valid: [{features: valid_x.npy, motion: valid_y.npy, mask: valid_mask.npy}]
  windows: {speaking_reach: 0}'
train='train: {epochs: 2, learning_rate: 2.0e-3, seed: 4, deterministic: true, progress: 0}'
printf '%s\n%s\n%s\n' "model: {type: regressor, feature_dim: 8, context: 2, output_dim: 3, hidden: [32, 16]}" "$data" "$train" > fnn.yaml
printf '%s\n%s\n%s\n' "model: {type: regressor, feature_dim: 8, context: 1, output_dim: 3, hidden: [lstm12, 8], sequence_length: 20}" "$data" "$train" > lstm.yaml
printf '%s\n%s\n%s\n' "model: {type: cccae, input_dim: 8, hidden: [16], bottleneck: 2}" "$data" "$train" > cccae.yaml
printf '%s\n%s\n%s\n' "model: {type: double_dcccae, wave_frame_dim: 8, wave_context: 1, wave_hidden: [16], wave_embedding: 3, motion_dim: 3, motion_frames: 3, motion_hidden: [16], motion_embedding: 2}" "$data" "$train" > double_dcccae.yaml
printf '%s\n%s\n%s\n' "model: {type: postfilter, window: 4, hop: 2, dim: 3, hidden: [16], bottleneck: 4}" "$data" "$train" > postfilter.yaml

# two_ranks OUT ARGS...: rank 1 in the background, rank 0 in the foreground; fails unless both
# succeed. Logs in OUT.rank{0,1}.err.
two_ranks() {
  local out=$1 port rc0=0 rc1=0
  shift
  port=$(free_port)
  "$MOTION" train "$@" --out "$out" --world-size 2 --rank 1 --master "127.0.0.1:$port" \
    > "$out.rank1.json" 2> "$out.rank1.err" &
  local p1=$!
  "$MOTION" train "$@" --out "$out" --world-size 2 --rank 0 --master "127.0.0.1:$port" \
    > "$out.rank0.json" 2> "$out.rank0.err" || rc0=$?
  wait "$p1" || rc1=$?
  [ "$rc0" = 0 ] && [ "$rc1" = 0 ] ||
    { cat "$out.rank0.err" "$out.rank1.err" >&2; fail "two ranks into $out: exit $rc0 and $rc1"; }
}
one() {  # OUT ARGS...
  local out=$1
  shift
  "$MOTION" train "$@" --out "$out" > "$out.json" 2> "$out.err" || { cat "$out.err" >&2; fail "one process into $out"; }
}
# same_weights A B TOL: every tensor of A/model.pt within TOL relative (max |a-b| / max |b|) of B's.
compare() {
  "$MOTION_PYTHON" - "$@" <<'PY'
import sys, torch
a, b, tol, want = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]
sa = torch.jit.load(f"{a}/model.pt").state_dict()
sb = torch.jit.load(f"{b}/model.pt").state_dict()
assert sa.keys() == sb.keys(), (sa.keys(), sb.keys())
worst = max(float((sa[k].double() - sb[k].double()).abs().max() / sb[k].double().abs().max().clamp_min(1e-30)) for k in sa)
print(f"{a} vs {b}: largest relative difference {worst:.3g}")
ok = worst <= tol
sys.exit(0 if ok == (want == "same") else 1)
PY
}

# 1. 2 ranks x batch 16 == 1 process x batch 32 (FNN, post-filter; LSTM: 8 vs 4 chunks; CCCAE,
#    double DCCCAE: 64 vs 32).
for net in fnn lstm cccae double_dcccae postfilter; do
  case $net in lstm) b=4 ;; cccae | double_dcccae) b=32 ;; *) b=16 ;; esac
  one "${net}_one" --config "$net.yaml" --set "train.batch_size=$((2 * b))"
  one "${net}_half" --config "$net.yaml" --set "train.batch_size=$b"
  two_ranks "${net}_two" --config "$net.yaml" --set "train.batch_size=$b"
  compare "${net}_two" "${net}_one" 1e-5 same || fail "$net: 2 ranks x $b differ from 1 x $((2 * b))"
  compare "${net}_half" "${net}_one" 1e-3 different || fail "$net: the check cannot tell batch $b from $((2 * b))"
  [ ! -e "${net}_two/train.rank1.log" ] || grep -q "\[rank 1/2\]\|dist: 2 ranks joined" "${net}_two/train.rank1.log" ||
    fail "$net: rank 1's log"
  "$MOTION_PYTHON" - "$net" <<'PY' || fail "$net: metrics of the 2-rank run"
import json, sys
net = sys.argv[1]
two = json.load(open(f"{net}_two/final_metrics.json"))
one = json.load(open(f"{net}_one/final_metrics.json"))
assert two["world_size"] == 2 and two["rank_steps"] == [two["steps"]] * 2, two
assert two["steps"] == one["steps"] and one["world_size"] == 1, (two, one)
# The losses every epoch logs: the whole minibatch's (training) and the whole validation set's.
for a, b in zip(open(f"{net}_two/metrics.jsonl"), open(f"{net}_one/metrics.jsonl")):
    a, b = json.loads(a), json.loads(b)
    for k in ("train_loss", "valid_loss"):
        assert abs(a[k] - b[k]) <= 1e-5 * abs(b[k]), (net, k, a[k], b[k])
print(net, "steps", two["steps"], "valid loss", two["last_epoch"]["valid_loss"], one["last_epoch"]["valid_loss"])
PY
done
[ -e fnn_two/train.rank1.log ] || fail "rank 1 kept no log"
[ ! -e fnn_two/.checkpoint.rank1.pt ] || fail "rank 1 left its checkpoint copy"

# 2. torchrun --no_python (underscore flags; -r 2 -t 2 or Python 3.11 crashes at start) equals
#    the flags launch byte for byte.
if have torchrun test -x "$TORCHRUN"; then
  port=$(free_port)
  "$TORCHRUN" -r 2 -t 2 --no_python --nnodes 1 --nproc_per_node 2 --master_port "$port" \
    --log_dir torchrun_logs "$MOTION" train --config fnn.yaml --set train.batch_size=16 \
    --out fnn_torchrun > torchrun.out 2> torchrun.err || { cat torchrun.err >&2; fail "torchrun launch"; }
  cmp fnn_torchrun/model.pt fnn_two/model.pt || fail "the torchrun launch differs from the flags launch"
  grep -q "torchrun agent store" torchrun_logs/*/attempt_0/1/stderr.log || fail "rank 1 did not join torchrun's store"
  # Two machines, emulated: two torchrun launches of one process each (--nnodes 2, --node_rank 1
  # and 0, the master's address given as another machine would need it), each with its own
  # --out as on a machine of its own; the same weights as the flags launch, byte for byte.
  port=$(free_port)
  "$TORCHRUN" -r 2 -t 2 --no_python --nnodes 2 --node_rank 1 --nproc_per_node 1 \
    --master_addr 127.0.0.1 --master_port "$port" --log_dir node1_logs "$MOTION" train \
    --config fnn.yaml --set train.batch_size=16 --out fnn_node1 > node1.out 2> node1.err &
  pn=$!
  rcn=0
  "$TORCHRUN" -r 2 -t 2 --no_python --nnodes 2 --node_rank 0 --nproc_per_node 1 \
    --master_addr 127.0.0.1 --master_port "$port" --log_dir node0_logs "$MOTION" train \
    --config fnn.yaml --set train.batch_size=16 --out fnn_nodes > node0.out 2> node0.err ||
    { cat node0.err >&2; fail "torchrun, node 0 of 2"; }
  wait $pn || rcn=$?
  [ $rcn = 0 ] || { cat node1.err >&2; fail "torchrun, node 1 of 2: exit $rcn"; }
  cmp fnn_nodes/model.pt fnn_two/model.pt || fail "the two-node torchrun launch differs from the flags launch"
  grep -q "rank 1 of 2" node1_logs/*/attempt_0/0/stderr.log || fail "node 1's process was not rank 1"
  [ ! -e fnn_node1/model.pt ] && [ ! -e fnn_node1/metrics.jsonl ] || fail "node 1 wrote the run's files"
  # Without -r/-t, Debian's torchrun 1.13 under Python 3.11 dies at start (docs/distributed.md);
  # when this stops failing, that paragraph is out of date.
  if "$TORCHRUN" --no_python --nnodes 1 --nproc_per_node 1 --master_port "$(free_port)" /bin/true \
      > torchrun_plain.out 2>&1; then
    fail "torchrun without -r 2 -t 2 now starts: update docs/distributed.md"
  fi
  grep -q "'NoneType' object has no attribute 'get'" torchrun_plain.out || fail "torchrun: $(tail -1 torchrun_plain.out)"
fi

# 3. A rank started with another configuration is refused on both ranks, naming it.
port=$(free_port)
"$MOTION" train --config fnn.yaml --set train.batch_size=16 --set train.learning_rate=1e-3 --out bad_cfg \
  --world-size 2 --rank 1 --master "127.0.0.1:$port" > /dev/null 2> bad_cfg.rank1.err &
p1=$!
rc0=0; rc1=0
"$MOTION" train --config fnn.yaml --set train.batch_size=16 --out bad_cfg --world-size 2 --rank 0 \
  --master "127.0.0.1:$port" > /dev/null 2> bad_cfg.rank0.err || rc0=$?
wait $p1 || rc1=$?
[ $rc0 -ne 0 ] && [ $rc1 -ne 0 ] || fail "a configuration mismatch was accepted ($rc0, $rc1)"
for r in 0 1; do
  grep -q "rank 1 refused: its configuration and data differs from rank 0's" bad_cfg.rank$r.err ||
    { cat bad_cfg.rank$r.err >&2; fail "rank $r: no clear refusal"; }
done
[ ! -e bad_cfg/model.pt ] || fail "a refused run left a model"

# 4. A rank killed mid-run: the other stops within the timeout with an error naming it.
port=$(free_port)
"$MOTION" train --config fnn.yaml --set train.batch_size=16 --set train.epochs=50 --out killed \
  --world-size 2 --rank 1 --master "127.0.0.1:$port" --stop-at-step 5 > /dev/null 2> killed.rank1.err &
p1=$!
"$MOTION" train --config fnn.yaml --set train.batch_size=16 --set train.epochs=50 --out killed \
  --world-size 2 --rank 0 --master "127.0.0.1:$port" --dist-timeout 20 > /dev/null 2> killed.rank0.err &
p0=$!
for _ in $(seq 1 600); do
  [ "$(awk '{print $3}' /proc/$p1/stat 2> /dev/null)" = T ] && break
  sleep 0.1
done
[ "$(awk '{print $3}' /proc/$p1/stat)" = T ] || fail "rank 1 did not reach step 5"
start=$(date +%s)
kill -KILL $p1
wait $p1 2> /dev/null || true
rc0=0
wait $p0 || rc0=$?
took=$(( $(date +%s) - start ))
[ $rc0 -ne 0 ] || fail "rank 0 went on after rank 1 was killed"
[ $took -le 25 ] || fail "rank 0 took $took s to stop (timeout 20 s)"
grep -q "rank 0 of 2: .*failed.*rank 1 stopped, failed or is unreachable" killed.rank0.err ||
  { cat killed.rank0.err >&2; fail "rank 0's error does not name rank 1"; }
echo "rank 0 stopped $took s after rank 1 was killed: $(grep -o 'rank 0 of 2: [^(]*' killed.rank0.err | head -1)"

# 5. Resume: a 2-rank run killed (both ranks) after step 7 and resumed with 2 ranks ends with the
#    uninterrupted 2-rank run's weights byte for byte; resuming with 1 process is refused.
port=$(free_port)
"$MOTION" train --config fnn.yaml --set train.batch_size=16 --set train.checkpoint_every=3 --out res \
  --world-size 2 --rank 1 --master "127.0.0.1:$port" --stop-at-step 7 > /dev/null 2> res.rank1.err &
p1=$!
"$MOTION" train --config fnn.yaml --set train.batch_size=16 --set train.checkpoint_every=3 --out res \
  --world-size 2 --rank 0 --master "127.0.0.1:$port" --stop-at-step 7 > /dev/null 2> res.rank0.err &
p0=$!
for p in $p0 $p1; do
  for _ in $(seq 1 600); do
    [ "$(awk '{print $3}' /proc/$p/stat 2> /dev/null)" = T ] && break
    sleep 0.1
  done
  [ "$(awk '{print $3}' /proc/$p/stat)" = T ] || fail "a rank did not reach step 7"
done
kill -KILL $p0 $p1
wait $p0 $p1 2> /dev/null || true
[ -s res/checkpoint.pt ] && [ ! -e res/model.pt ] || fail "no checkpoint before the kill"
rc=0
"$MOTION" train --config fnn.yaml --set train.batch_size=16 --set train.checkpoint_every=3 --out res \
  --resume > /dev/null 2> res.one.err || rc=$?
[ $rc -ne 0 ] && grep -q "written by 2 process(es); resume it with the same world size, not 1" res.one.err ||
  { cat res.one.err >&2; fail "resuming a 2-rank checkpoint in 1 process was not refused"; }
two_ranks res --config fnn.yaml --set train.batch_size=16 --set train.checkpoint_every=3 --resume
grep -q "resumed from rank 0's" res.rank1.err || fail "rank 1 did not resume from rank 0's checkpoint"
two_ranks res_ref --config fnn.yaml --set train.batch_size=16 --set train.checkpoint_every=3
cmp res/model.pt res_ref/model.pt || fail "kill + resume of 2 ranks differs from the uninterrupted run"
finish "dist_train: 2 x B/2 == 1 x B for fnn, lstm, cccae, double_dcccae, postfilter; torchrun (1 and 2 nodes) == flags; refusal, killed rank, resume"
