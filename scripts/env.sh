# Sourced by run.sh and test.sh: the environment every wheelsim command runs in.
export MUJOCO_GL="${MUJOCO_GL:-egl}"
export PYOPENGL_PLATFORM="${PYOPENGL_PLATFORM:-egl}"
export RERUN_ANALYTICS=0 FORCE_RERUN_ANALYTICS=false
export PYTHONHASHSEED=0
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
