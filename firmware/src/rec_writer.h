/* rec_writer.h - the recorder's output: writes completed blocks to the file, either in the
 * caller's thread (synchronous) or through a bounded queue drained by one writer thread.
 *
 * The thread only calls write(), fsync() and close(); it never reads a clock (the simulator's
 * virtual time supports single-threaded clocks only) and it waits on a condition variable
 * without timeout. Everything time-based (when to fsync) is decided by the caller.
 *
 * Error rule: int calls return 0 or a negative errno. The first write/fsync/close error is
 * sticky: recw_error() and every later call return it, and nothing more is written (queued
 * buffers are dropped; a queued fd switch still closes the old fd). -ENOBUFS from recw_write is
 * not sticky: the queue was full, nothing was queued. An empty queue accepts any one write, so
 * a flush is never refused for its size alone.
 */
#ifndef IMULOG_REC_WRITER_H
#define IMULOG_REC_WRITER_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

struct rec_writer;

/* Take ownership of fd (closed by recw_close, and on failure here). threaded: start the writer
 * thread with a queue of queue_bytes. NULL on failure, *err set. */
struct rec_writer *recw_open(int fd, bool threaded, size_t queue_bytes, int *err);

/* Write n buffers, in order (one writev() per up to 16 buffers handed over together), then,
 * if then_fsync, fsync the file: one hand-over to the thread (all or nothing for the queue:
 * -ENOBUFS if the queued bytes plus the total would exceed the queue and the queue is not
 * empty). The buffers are copied; the caller keeps them. */
int recw_write(struct rec_writer *w, const uint8_t *const bufs[], const size_t lens[],
	       unsigned int n, bool then_fsync);
/* fsync the file (synchronous) or queue an fsync after everything queued so far. A file that
 * cannot be synced (EINVAL, EROFS: a pipe, /dev/null) is not an error. */
int recw_fsync(struct rec_writer *w);
/* fsync and close the current fd after everything queued so far, and continue with new_fd
 * (owned from now on). */
int recw_switch(struct rec_writer *w, int new_fd);
/* Wait until the writer thread has done everything queued (immediate when synchronous). */
int recw_wait(struct rec_writer *w);
/* 0 or the sticky negative errno (lock-free; cheap enough for every record). */
int recw_error(const struct rec_writer *w);
/* Finish everything queued, stop and join the thread, close the fd, free w. Returns the sticky
 * error, else the close() error, else 0. */
int recw_close(struct rec_writer *w);

#endif
