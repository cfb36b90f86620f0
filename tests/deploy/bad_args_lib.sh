# Shared by the ctests of deploy scripts' argument checks (sourced): check WANT ARGS... runs
# $script with ARGS and expects exit 2 and a message containing WANT; $bad is set to 1 otherwise.
bad=0
check() {
  want="$1"
  shift
  msg="$("$script" "$@" 2>&1)"
  rc=$?
  if [ $rc != 2 ] || [[ "$msg" != *"$want"* ]]; then
    echo "FAIL: $(basename "$script") $* exited $rc (want 2), said: $msg (want it to name '$want')"
    bad=1
  else
    echo "ok: $(basename "$script") $* -> $(echo "$msg" | head -1)"
  fi
}
