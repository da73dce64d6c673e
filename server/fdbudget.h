/*
 * fdbudget.h - how many descriptors mdcd may spend on connections (RELIABILITY.md, "Faults
 * found by probing", the descriptor limit). Called once at start, loop thread.
 */
#ifndef SRV_FDBUDGET_H
#define SRV_FDBUDGET_H

/* Raises the soft RLIMIT_NOFILE towards the hard limit as far as max_connections needs,
 * keeps a reserve for what is open now, and writes the descriptors lws may use (*fd_budget)
 * and the connections that fit (*max_conns, max_connections or fewer, with a warning). */
void srv_fd_budget(int max_connections, int *fd_budget, int *max_conns);

#endif
