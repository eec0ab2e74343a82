/* qemu_sockopt_shim.c: preloaded into the arm64 sensor_agent when it runs
 * under qemu-aarch64 on this host (tests/cross/arm64_agent_test.sh), never
 * on a board.
 *
 * Debian 12's qemu-user (7.2) does not translate setsockopt(IPPROTO_IP,
 * IP_MULTICAST_IF) and answers ENOPROTOOPT. Fast DDS sets that option on
 * every UDPv4 output socket and, when it fails, opens no output channel at
 * all: the emulated participant receives discovery but never sends a
 * datagram. This shim turns exactly that failure into success; the socket
 * keeps the kernel's default multicast interface, which does not matter
 * here, where discovery goes to unicast initial peers on 127.0.0.1. Every
 * other call goes to the real setsockopt unchanged.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <netinet/in.h>
#include <string.h>
#include <sys/socket.h>

typedef int (*setsockopt_fn)(int, int, int, const void*, socklen_t);

int setsockopt(int fd, int level, int name, const void* value, socklen_t length) {
  static setsockopt_fn real = 0;
  if (!real) {
    /* dlsym returns an object pointer; copy its bytes (POSIX's way, and
       -Wpedantic-clean) instead of casting it to a function pointer. */
    void* symbol = dlsym(RTLD_NEXT, "setsockopt");
    if (!symbol) {
      errno = ENOSYS;
      return -1;
    }
    memcpy(&real, &symbol, sizeof real);
  }
  const int result = real(fd, level, name, value, length);
  if (result != 0 && errno == ENOPROTOOPT && level == IPPROTO_IP && name == IP_MULTICAST_IF) {
    errno = 0;
    return 0;
  }
  return result;
}
