/* serial_sink.h - the serial stream's output: a tty in raw mode, fed through a bounded queue by
 * its own thread, so a slow or blocked link never stalls the caller (docs/imulogd.md, "Serial
 * streaming"; the bytes: docs/format.md, "Serial stream").
 *
 * serial_sink_send() copies a body (the file header or one block) into the queue and gives it
 * the next frame_seq; when the queue cannot take it, the frame is dropped and counted instead
 * (never waited for). The thread encodes each frame (serial_frame.h) and writes it to the tty,
 * which is open O_NONBLOCK: on EAGAIN it waits for the tty to become writable. It never reads a
 * clock: the waits are ppoll(2) system calls made directly (not through libc's poll), so under
 * imusim's virtual time they still wait for the device in real time, as the UART drains.
 *
 * A write error other than EAGAIN/EINTR (EIO: the other end hung up) ends the stream: the error
 * is kept (serial_sink_stats().link_err) and every later frame is dropped and counted; the
 * recording itself goes on. serial_sink_close() lets the thread send what is queued while the
 * link makes progress, gives up after wait_ms without progress (the rest is counted as
 * dropped), and joins it.
 *
 * Error rule: int calls return 0 or a negative errno. No global state.
 */
#ifndef IMULOG_SERIAL_SINK_H
#define IMULOG_SERIAL_SINK_H

#include <stddef.h>
#include <stdint.h>

#define SERIAL_QUEUE_MIN_BYTES (256u << 10)  /* the queue holds at least 256 KiB ... */
#define SERIAL_QUEUE_SECONDS 2u              /* ... or 2 s of the line rate */
#define SERIAL_CLOSE_WAIT_MS 2000            /* close: give up after 2 s without progress */

struct serial_sink;

struct serial_sink_stats {
	uint32_t offered;    /* frames handed to serial_sink_send (= next frame_seq) */
	uint32_t sent;       /* frames written whole to the tty */
	uint64_t bytes_sent; /* wire bytes written */
	uint32_t dropped;    /* frames not sent: queue full, link failed, close gave up */
	int link_err;        /* 0, or the negative errno that ended the stream */
};

/* Open path (O_WRONLY|O_NOCTTY|O_NONBLOCK), raw mode (cfmakeraw) at baud (8N1, no flow
 * control), start the thread with a queue of queue_bytes (0: SERIAL_QUEUE_MIN_BYTES) and send
 * one 0x00 (ends whatever a receiver has buffered). Errors: -EINVAL (not a standard rate),
 * -ENOTTY (not a terminal), or open/tcsetattr/pthread_create's errno. */
int serial_sink_open(const char *path, unsigned int baud, size_t queue_bytes,
		     struct serial_sink **out);
/* Queue a frame of type SFRAME_HEADER or SFRAME_BLOCK with a copy of body. 0 if queued;
 * -ENOBUFS if dropped (queue full, or the stream has ended), -ENOMEM; both counted. An empty
 * queue takes any one frame. */
int serial_sink_send(struct serial_sink *s, uint8_t type, const uint8_t *body, size_t len);
/* Frames dropped so far (lock-free). */
uint32_t serial_sink_dropped(const struct serial_sink *s);
/* The counters now. */
void serial_sink_stats(const struct serial_sink *s, struct serial_sink_stats *st);
/* Send what is queued (giving up after wait_ms without progress), stop and join the thread,
 * close the tty, free s; *st (may be NULL) gets the final counters. Returns link_err. */
int serial_sink_close(struct serial_sink *s, int wait_ms, struct serial_sink_stats *st);

#endif
