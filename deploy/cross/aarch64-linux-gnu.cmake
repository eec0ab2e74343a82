# CMake toolchain file: the robot's arm64 (aarch64) agent, cross-built on a
# Debian 12 amd64 host with Debian's cross compiler (g++-aarch64-linux-gnu,
# the compiler of crossbuild-essential-arm64) against a sysroot of Debian 12
# arm64 packages. deploy/cross/build_arm64.sh makes the sysroot and runs
# CMake with this file; see deploy/cross/README.md.
#
#   cmake -S . -B build-arm64 -DCMAKE_TOOLCHAIN_FILE=deploy/cross/aarch64-linux-gnu.cmake \
#         -DRGBD_ARM64_SYSROOT=/opt/rgbd-arm64/sysroot -DRGBD_AGENT_ONLY=ON
#
# Target libraries, headers and CMake packages come only from the sysroot;
# programs (fastddsgen, protoc, pkg-config, ccache) only from the host, so the
# generated code is produced natively while the compiler targets arm64.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

# The sysroot: -DRGBD_ARM64_SYSROOT, else $RGBD_ARM64_SYSROOT, else the
# script's default. try_compile projects re-read this file and get the value
# through CMAKE_TRY_COMPILE_PLATFORM_VARIABLES.
if(NOT RGBD_ARM64_SYSROOT)
  if(DEFINED ENV{RGBD_ARM64_SYSROOT})
    set(RGBD_ARM64_SYSROOT "$ENV{RGBD_ARM64_SYSROOT}")
  else()
    set(RGBD_ARM64_SYSROOT /opt/rgbd-arm64/sysroot)
  endif()
endif()
if(NOT EXISTS "${RGBD_ARM64_SYSROOT}/usr/include/aarch64-linux-gnu")
  message(FATAL_ERROR "RGBD_ARM64_SYSROOT=${RGBD_ARM64_SYSROOT} is not an arm64 sysroot "
                      "(no usr/include/aarch64-linux-gnu): run deploy/cross/build_arm64.sh")
endif()
set(RGBD_ARM64_SYSROOT "${RGBD_ARM64_SYSROOT}" CACHE PATH "Debian 12 arm64 sysroot of the cross build")
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES RGBD_ARM64_SYSROOT)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
set(CMAKE_SYSROOT "${RGBD_ARM64_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH "${RGBD_ARM64_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# pkg-config (libopenni2) reads the sysroot's .pc files and prefixes their
# paths with the sysroot.
set(ENV{PKG_CONFIG_PATH} "")
set(ENV{PKG_CONFIG_LIBDIR}
    "${RGBD_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:${RGBD_ARM64_SYSROOT}/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${RGBD_ARM64_SYSROOT}")

# Executables built here run on this host under qemu-user with the sysroot's
# loader and libraries (CTest, try_run).
find_program(RGBD_QEMU_AARCH64 qemu-aarch64)
if(RGBD_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR "${RGBD_QEMU_AARCH64};-L;${RGBD_ARM64_SYSROOT}")
endif()
