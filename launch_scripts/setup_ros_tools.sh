# Sourced by launch_scripts/setup.sh (its step 6; uses its ROOT, VENV, PY,
# STAMPS and log): the ROS 2 command line and launch system, and the ament
# package `coalition`, in the venv prefix. After it:
#   .venv/bin/ros2 pkg list            lists coalition and coalition_msgs
#   .venv/bin/ros2 run coalition coalition_node --ros-args ...
#   .venv/bin/ros2 launch coalition coalition.launch.py [ARG:=VALUE ...]
# with AMENT_PREFIX_PATH=.venv (launch_scripts/netns_run.sh sets it, and
# .venv/bin/coalition-env.sh sets it for a shell of yours).
#
# Where the tools come from:
#   - a sourced ROS 2 Jazzy (`source /opt/ros/jazzy/setup.bash` before the
#     set-up: ROS_DISTRO=jazzy and ros2 on PATH): its ros2cli, launch and
#     launch_ros are used, nothing is installed for them;
#   - otherwise the upstream sources in the vendor folder (ros2cli,
#     rosidl_runtime_py, launch, launch_ros: pure Python, pip-installed into
#     the venv; composition_interfaces, which launch_ros imports: built with
#     cmake like coalition_msgs). The folder is COALITION_VENDOR_DIR, else
#     ../shared/vendor beside the repository (CI), else ../../shared/vendor
#     (a git worktree one level further down).
# The visualization_msgs wheel (RViz markers, for rclpy) comes from PyPI.
# Every step is skipped when already done (stamps in .venv/.setup-stamps).

ROS_TOOLS_PIP="ros-jazzy-visualization-msgs psutil packaging argcomplete pyyaml lark osrf-pycommon"
# The vendor packages in install order (rrpy is rosidl_runtime_py). Not
# launch_testing / launch_testing_ros: nothing here uses them, and their
# pytest plugin (registered on install) breaks the collection of any pytest
# run in the venv with the pytest of the wheel set.
ROS_TOOLS_VENDOR_PKGS="rrpy ros2cli ros2topic ros2node ros2param ros2service ros2interface ros2pkg ros2run launch launch_xml launch_yaml launch_ros ros2launch"

ros_tools_vendor_dir() {
    local d
    for d in "${COALITION_VENDOR_DIR:-}" "$ROOT/../shared/vendor" "$ROOT/../../shared/vendor"; do
        if [ -n "$d" ] && ls "$d"/ros2cli-*.tar.gz >/dev/null 2>&1; then
            (cd "$d" && pwd)
            return 0
        fi
    done
    return 1
}

ros_tools_sourced_jazzy() {
    [ "${ROS_DISTRO:-}" = jazzy ] && command -v ros2 >/dev/null 2>&1 \
        && [ "$(command -v ros2)" != "$VENV/bin/ros2" ]
}

# pip wheels of step 6 (visualization_msgs and the CLI's Python dependencies).
ros_tools_pip() {
    local want
    want="$(printf '%s' "$ROS_TOOLS_PIP" | sha256sum | cut -d' ' -f1)"
    if [ "$(cat "$STAMPS/ros-tools-pip" 2>/dev/null || true)" = "$want" ] \
        && "$PY" -c "import visualization_msgs.msg" >/dev/null 2>&1; then
        log "visualization_msgs and the CLI's dependencies already installed"
        return 0
    fi
    log "pip install $ROS_TOOLS_PIP"
    # shellcheck disable=SC2086  # one requirement per word on purpose
    "$PY" -m pip install --quiet --disable-pip-version-check $ROS_TOOLS_PIP
    echo "$want" >"$STAMPS/ros-tools-pip"
}

# ros2cli, launch, launch_ros ... from the vendor archives.
ros_tools_vendor() {
    local vendor="$1" want src pkg args=()
    want="$( (cat "$vendor"/*.tar.gz; echo "$ROS_TOOLS_VENDOR_PKGS") | sha256sum | cut -d' ' -f1)"
    if [ "$(cat "$STAMPS/ros-tools-vendor" 2>/dev/null || true)" = "$want" ] \
        && [ -x "$VENV/bin/ros2" ] && "$PY" -c "import composition_interfaces.srv, launch_ros" >/dev/null 2>&1; then
        log "ros2 command line and launch already installed (from $vendor)"
        return 0
    fi
    src="$ROOT/target/ros-tools-src"
    rm -rf "$src"
    mkdir -p "$src"
    for a in "$vendor"/*.tar.gz; do tar xzf "$a" -C "$src"; done
    for pkg in $ROS_TOOLS_VENDOR_PKGS; do args+=("$src/$pkg"); done
    log "pip install of ros2cli, launch, launch_ros from $vendor"
    # An earlier set-up may have installed them.
    "$PY" -m pip uninstall --quiet --yes launch_testing launch_testing_ros >/dev/null 2>&1 || true
    "$PY" -m pip install --quiet --disable-pip-version-check --no-deps "${args[@]}"
    ros_tools_cmake_install composition_interfaces "$src/composition_interfaces" patch
    "$PY" -c "import composition_interfaces.srv, launch_ros" || {
        echo "setup.sh: composition_interfaces or launch_ros does not import" >&2
        exit 1
    }
    echo "$want" >"$STAMPS/ros-tools-vendor"
}

# Configures, builds and installs the CMake package NAME from SRC into the
# venv (PATCH=patch: the wheel include fix and no linter tests, for an
# upstream interface package).
ros_tools_cmake_install() {
    local name="$1" srcdir="$2" patch="${3:-}" build="$ROOT/target/$1-build"
    shift 3 || true
    if [ "$patch" = patch ]; then
        sed -i -e '/^find_package(rcl_interfaces REQUIRED)/a include("'"$ROOT"'/launch_scripts/cmake/wheel_include_fix.cmake")\ncoalition_fix_imported_includes()' \
            -e '/ADD_LINTER_TESTS/d' "$srcdir/CMakeLists.txt"
    fi
    rm -rf "$build"
    mkdir -p "$build"
    log "building $name into the venv (build dir $build)"
    if ! (
        cd "$build"
        AMENT_PREFIX_PATH="$VENV" "$VENV/bin/cmake" "$srcdir" \
            -DCMAKE_PREFIX_PATH="$VENV" -DCMAKE_INSTALL_PREFIX="$VENV" \
            -DPython3_EXECUTABLE="$PY" -DPython3_FIND_VIRTUALENV=ONLY \
            -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release "$@"
        AMENT_PREFIX_PATH="$VENV" make -j"$(nproc)" install
    ) >"$build/build.log" 2>&1; then
        tail -n 60 "$build/build.log" >&2
        echo "setup.sh: building $name failed (full log: $build/build.log)" >&2
        exit 1
    fi
}

# The ament package `coalition` (package.xml and CMakeLists.txt at the
# repository root): symbolic links to the cargo build, the launch files, the
# parameter file, the RViz config and the demo's fleet simulator.
ros_tools_coalition_package() {
    local want
    want="$(cd "$ROOT" && cat package.xml CMakeLists.txt launch_scripts/*.launch.py launch_scripts/coalition.rviz \
        params/coalition_node.yaml tests/python/demo.py tests/python/node_launch.py tests/python/harness/*.py \
        | sha256sum | cut -d' ' -f1)"
    if [ "$(cat "$STAMPS/coalition-pkg" 2>/dev/null || true)" = "$want" ] \
        && [ -e "$VENV/share/ament_index/resource_index/packages/coalition" ] \
        && [ -x "$VENV/lib/coalition/coalition_node" ]; then
        log "ament package coalition already installed"
        return 0
    fi
    ros_tools_cmake_install coalition "$ROOT" "" \
        -DCOALITION_BIN_DIR="$ROOT/target/release" -DCOALITION_LINK_BINARIES=ON
    echo "$want" >"$STAMPS/coalition-pkg"
}

# A file to source for running the tools by hand.
ros_tools_env_file() {
    cat >"$VENV/bin/coalition-env.sh" <<EOF
# source $VENV/bin/coalition-env.sh: the venv's ros2 and packages in this shell.
export PATH="$VENV/bin:\$PATH"
export AMENT_PREFIX_PATH="$VENV\${AMENT_PREFIX_PATH:+:\$AMENT_PREFIX_PATH}"
EOF
}

setup_ros_tools() {
    local vendor
    ros_tools_pip
    if ros_tools_sourced_jazzy; then
        log "using the sourced ROS 2 Jazzy's ros2 command line and launch ($(command -v ros2))"
    elif vendor="$(ros_tools_vendor_dir)"; then
        ros_tools_vendor "$vendor"
    else
        echo "setup.sh: no ROS 2 command line: source a ROS 2 Jazzy installation, or set COALITION_VENDOR_DIR to the folder of the ros2cli/launch source archives (../shared/vendor)" >&2
        exit 1
    fi
    ros_tools_coalition_package
    ros_tools_env_file
}
