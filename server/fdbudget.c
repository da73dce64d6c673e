/*
 * fdbudget.c - the descriptor budget of the daemon (fdbudget.h).
 */
#include "fdbudget.h"

#include <dirent.h>
#include <sys/resource.h>

#include "log.h"

/* Descriptors open in this process now (/proc/self/fd, less the directory's own), or -1. */
static int count_open_fds(void) {
    DIR *d = opendir("/proc/self/fd");
    if (!d) return -1;
    int n = 0;
    for (struct dirent *e; (e = readdir(d));)
        if (e->d_name[0] != '.') n++;
    closedir(d);
    return n - 1;
}

/* The descriptor budget: keeps a reserve for what is open now plus FD_RESERVE (a model
 * reload, TLS files, /proc reads), gives lws room for max_connections WebSockets and
 * FD_HTTP_ROOM HTTP requests (lws stops polling the listening socket when its table is full,
 * so the loop cannot spin on EMFILE), raises the soft RLIMIT_NOFILE towards the hard limit as
 * far as that needs, and when the limit is too small clamps max_connections so that HTTP
 * probes (/healthz, /readyz, /metrics) still find descriptors with every WebSocket slot
 * taken. */
enum { FD_RESERVE = 16, FD_HTTP_ROOM = 16, FD_HTTP_EXTRA = 240 };
void srv_fd_budget(int max_connections, int *fd_budget, int *max_conns) {
    int open_now = count_open_fds();
    if (open_now < 0) open_now = 16;
    long need = (long) max_connections + FD_HTTP_ROOM + FD_HTTP_EXTRA + open_now + FD_RESERVE;
    struct rlimit rl;
    long soft = 1024;
    if (getrlimit(RLIMIT_NOFILE, &rl) == 0) {
        long before = rl.rlim_cur == RLIM_INFINITY ? need : (long) rl.rlim_cur;
        if (before < need && rl.rlim_cur != rl.rlim_max) {
            rlim_t want = rl.rlim_max == RLIM_INFINITY || (long) rl.rlim_max > need ? (rlim_t) need
                                                                                    : rl.rlim_max;
            struct rlimit nr = {want, rl.rlim_max};
            if (setrlimit(RLIMIT_NOFILE, &nr) == 0) {
                srv_log(SRV_LOG_INFO, "descriptor limit raised", "soft=%ld was=%ld hard=%ld",
                        (long) want, before,
                        rl.rlim_max == RLIM_INFINITY ? -1L : (long) rl.rlim_max);
                rl.rlim_cur = want;
            }
        }
        soft =
            rl.rlim_cur == RLIM_INFINITY || (long) rl.rlim_cur > need ? need : (long) rl.rlim_cur;
    }
    long budget = soft - open_now - FD_RESERVE;
    if (budget < 8) budget = 8;
    *fd_budget = (int) budget;
    long allowed = budget - FD_HTTP_ROOM;
    if (allowed < 1) allowed = 1;
    *max_conns = max_connections;
    if (*max_conns > allowed) {
        *max_conns = (int) allowed;
        srv_log(SRV_LOG_WARN, "max_connections lowered to fit the descriptor limit",
                "max_connections=%d using=%d nofile=%ld open=%d reserve=%d "
                "hint=\"raise LimitNOFILE (systemd) or ulimit -n\"",
                max_connections, *max_conns, soft, open_now, FD_RESERVE + FD_HTTP_ROOM);
    }
}
