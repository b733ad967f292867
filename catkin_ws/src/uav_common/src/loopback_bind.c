/* LD_PRELOAD shim: keeps roscpp programs' servers on loopback unless the user opted in to the network.
 *
 * Why: libxmlrpcpp (every roscpp node's XML-RPC server) binds INADDR_ANY whatever ROS_IP says, so rosout and
 * `rosbag record` accept `shutdown` from anyone on the network; rospy and the Python master already bind loopback
 * for a loopback ROS_IP (rosgraph.network.get_bind_address). Network namespaces would be the clean fix, but Docker
 * refuses them, so this library wraps bind() instead (docs/network.md).
 *
 * What: a bind() to the IPv4 wildcard (INADDR_ANY) becomes 127.0.0.1 and one to the IPv6 wildcard (in6addr_any)
 * becomes ::1; the port and every other field are kept. Only when both hold:
 *  - roscpp is in the process: libroscpp.so* or libxmlrpcpp.so* is among the loaded objects (dl_iterate_phdr, the
 *    dynamic linker's own list: it sees libraries linked at start and those dlopen()ed since, needs no /proc, and
 *    cannot be fooled by a file name in argv). Checked at each wildcard bind until seen, then remembered, so a
 *    program that loads roscpp late (a plugin) is still covered. Other programs are untouched.
 *  - the user did not opt in. The one rule, rospy's: the address the node advertises is the first __hostname:= or
 *    __ip:= remapping on the command line, else ROS_HOSTNAME if set, else ROS_IP if set; the node opted in to the
 *    network when that address is non-empty and not loopback (not "localhost", not 127.*, not "::1").
 *    Read once, at the first wildcard bind (roscpp reads them once too, at ros::init).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <link.h>
#include <netinet/in.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

typedef int (*bind_fn)(int, const struct sockaddr *, socklen_t);

#define STATE_UNKNOWN 0
#define STATE_NO 1
#define STATE_YES 2

/* Written with relaxed atomics: two threads racing compute the same answer. */
static int roscpp_state = STATE_UNKNOWN;
static int opt_in_state = STATE_UNKNOWN;

static int is_loopback_name(const char *address)
{
    return strcmp(address, "localhost") == 0 || strncmp(address, "127.", 4) == 0 || strcmp(address, "::1") == 0;
}

/* dl_iterate_phdr callback: 1 (stop) at the first object whose file name is libroscpp.so* or libxmlrpcpp.so*. */
static int find_roscpp(struct dl_phdr_info *info, size_t size, void *data)
{
    (void)size;
    (void)data;
    const char *name = info->dlpi_name;
    if (name == NULL || name[0] == '\0')
        return 0;
    const char *base = strrchr(name, '/');
    base = base ? base + 1 : name;
    return strncmp(base, "libroscpp.so", 12) == 0 || strncmp(base, "libxmlrpcpp.so", 14) == 0;
}

static int roscpp_loaded(void)
{
    if (__atomic_load_n(&roscpp_state, __ATOMIC_RELAXED) == STATE_YES)
        return 1;
    int found = dl_iterate_phdr(find_roscpp, NULL) != 0;
    if (found)
        __atomic_store_n(&roscpp_state, STATE_YES, __ATOMIC_RELAXED);
    return found;
}

/* The first __hostname:= or __ip:= value of /proc/self/cmdline, copied into out (size n); 0 when there is none. */
static int remapped_address(char *out, size_t n)
{
    static const char *prefixes[] = {"__hostname:=", "__ip:="};
    int fd = open("/proc/self/cmdline", O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return 0;
    char buf[32768];
    ssize_t len = read(fd, buf, sizeof buf - 1);
    close(fd);
    if (len <= 0)
        return 0;
    buf[len] = '\0'; /* a command line longer than the buffer loses only its tail's remappings */
    for (char *arg = buf; arg < buf + len; arg += strlen(arg) + 1) {
        for (size_t k = 0; k < sizeof prefixes / sizeof prefixes[0]; k++) {
            size_t plen = strlen(prefixes[k]);
            if (strncmp(arg, prefixes[k], plen) == 0) {
                strncpy(out, arg + plen, n - 1);
                out[n - 1] = '\0';
                return 1;
            }
        }
    }
    return 0;
}

static int opted_in(void)
{
    int state = __atomic_load_n(&opt_in_state, __ATOMIC_RELAXED);
    if (state != STATE_UNKNOWN)
        return state == STATE_YES;
    char remapped[256];
    const char *address = NULL;
    if (remapped_address(remapped, sizeof remapped))
        address = remapped;
    else if ((address = getenv("ROS_HOSTNAME")) == NULL)
        address = getenv("ROS_IP");
    int yes = address != NULL && address[0] != '\0' && !is_loopback_name(address);
    __atomic_store_n(&opt_in_state, yes ? STATE_YES : STATE_NO, __ATOMIC_RELAXED);
    return yes;
}

/* 1 when addr is the IPv4 or IPv6 wildcard, with room for the whole address. */
static int is_wildcard(const struct sockaddr *addr, socklen_t len)
{
    if (addr == NULL)
        return 0;
    if (addr->sa_family == AF_INET && len >= (socklen_t)sizeof(struct sockaddr_in))
        return ((const struct sockaddr_in *)addr)->sin_addr.s_addr == htonl(INADDR_ANY);
    if (addr->sa_family == AF_INET6 && len >= (socklen_t)sizeof(struct sockaddr_in6))
        return IN6_IS_ADDR_UNSPECIFIED(&((const struct sockaddr_in6 *)addr)->sin6_addr);
    return 0;
}

__attribute__((visibility("default"))) int bind(int fd, const struct sockaddr *addr, socklen_t len)
{
    static bind_fn real_bind;
    bind_fn real = __atomic_load_n(&real_bind, __ATOMIC_RELAXED);
    if (real == NULL) {
        real = (bind_fn)dlsym(RTLD_NEXT, "bind");
        if (real == NULL) {
            errno = ENOSYS;
            return -1;
        }
        __atomic_store_n(&real_bind, real, __ATOMIC_RELAXED);
    }
    if (!is_wildcard(addr, len) || !roscpp_loaded() || opted_in())
        return real(fd, addr, len);
    struct sockaddr_storage local;
    memcpy(&local, addr, len < (socklen_t)sizeof local ? len : sizeof local);
    if (addr->sa_family == AF_INET)
        ((struct sockaddr_in *)&local)->sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    else
        ((struct sockaddr_in6 *)&local)->sin6_addr = in6addr_loopback;
    return real(fd, (const struct sockaddr *)&local, len < (socklen_t)sizeof local ? len : sizeof local);
}
