# Source this file (bash):  source ./env.sh   (works from any directory)
# Activates .venv, makes the built workspace (install/) and the ROS 2 packages visible,
# and puts the `maglev` CLI on PATH.  Run ./setup.sh first.
# Safe to source from scripts running with `set -euo pipefail`.

# remember the caller's -e/-u (restored at the end; $(set +o) would not see -e)
case $- in *e*) _maglev_e=1 ;; *) _maglev_e=0 ;; esac
case $- in *u*) _maglev_u=1 ;; *) _maglev_u=0 ;; esac
set +eu
_maglev_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"

_maglev_prepend() {  # _maglev_prepend VAR DIR: put DIR first in VAR, without duplicates
  local _cur _out _p
  eval "_cur=\${$1:-}"
  _out="$2"
  local IFS=:
  for _p in $_cur; do
    [ -n "$_p" ] && [ "$_p" != "$2" ] && _out="$_out:$_p"
  done
  export "$1=$_out"
}

_maglev_ensure() {  # _maglev_ensure VAR DIR: append DIR to VAR unless it is already there
  local _cur
  eval "_cur=\${$1:-}"
  case ":$_cur:" in
    *":$2:"*) ;;
    *) export "$1=${_cur:+$_cur:}$2" ;;
  esac
}

_maglev_main() {
  local venv="$_maglev_root/.venv"
  if [ ! -x "$venv/bin/python" ]; then
    echo "env.sh: $venv not found; run $_maglev_root/setup.sh first" >&2
    return 1
  fi
  local distro=""
  [ -f "$venv/.maglev-ros-distro" ] && distro="$(cat "$venv/.maglev-ros-distro")"
  if [ -n "$distro" ]; then
    # System ROS 2 install (./setup.sh --ros-distro-path or /opt/ros/jazzy).
    if [ ! -f "$distro/setup.bash" ]; then
      echo "env.sh: $distro/setup.bash not found (re-run ./setup.sh)" >&2
      return 1
    fi
    source "$distro/setup.bash"
  fi

  source "$venv/bin/activate"

  # ROS from PyPI wheels: they ship no local_setup.* files, so the venv prefix must be named
  # explicitly, before and after install/setup.bash (which drops entries outside its chain).
  if [ -z "$distro" ]; then
    _maglev_ensure AMENT_PREFIX_PATH "$venv"
    _maglev_ensure CMAKE_PREFIX_PATH "$venv"
  fi
  if [ -f "$_maglev_root/install/setup.bash" ]; then
    source "$_maglev_root/install/setup.bash"
  else
    echo "env.sh: $_maglev_root/install/setup.bash not found; run ./setup.sh to build" >&2
  fi
  if [ -z "$distro" ]; then
    # keep the venv prefix after the workspace entries that setup.bash put first
    _maglev_ensure AMENT_PREFIX_PATH "$venv"
    _maglev_ensure CMAKE_PREFIX_PATH "$venv"
  fi

  # `maglev` console script of maglev_bringup (install_scripts=$base/lib/maglev_bringup)
  _maglev_prepend PATH "$_maglev_root/install/maglev_bringup/lib/maglev_bringup"

  export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
  # Discovery stays on this host unless the shell already chose otherwise (two hosts: docs/hardware.md).
  export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
  export MAGLEV_ROOT="$_maglev_root"
  return 0
}

_maglev_main
_maglev_rc=$?
unset -f _maglev_main _maglev_prepend _maglev_ensure
unset _maglev_root
[ "$_maglev_u" = 1 ] && set -u
[ "$_maglev_e" = 1 ] && set -e
unset _maglev_e _maglev_u
# `return` works when sourced; `(exit)` keeps a mistaken `bash env.sh` harmless.
return "$_maglev_rc" 2>/dev/null || (exit "$_maglev_rc")
