# Sourced by the launch scripts that run sweeps: `stoppable CMD...` runs CMD as a child and returns its
# exit code; a SIGTERM sent to the script alone, or Ctrl-C, is handed to it as SIGTERM and waited for (a
# sweep then has each running job save its round and end, src/astg_rl/cli/sweep.py), and the script exits
# 143 (130 on Ctrl-C) without starting its next command. Without it, `kill <script>` left the sweep
# running. (A child started with & by a script ignores SIGINT, as Unix has it: hence SIGTERM for both.)
stopped_by=
stoppable() {
  "$@" &
  local child=$! code=0
  trap 'stopped_by=143; kill -TERM "$child" 2>/dev/null' TERM
  trap 'stopped_by=130; kill -TERM "$child" 2>/dev/null' INT
  wait "$child" || code=$?
  while kill -0 "$child" 2>/dev/null; do  # a trapped signal ends `wait` early: wait for the child itself
    wait "$child" || code=$?
  done
  trap - TERM INT
  [ -z "$stopped_by" ] || exit "$stopped_by"
  return "$code"
}
