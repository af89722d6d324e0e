/* serial_sink.c - the tty output of the serial stream, with its own thread (serial_sink.h). */
#include "serial_sink.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <sys/syscall.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "serial_baud.h"
#include "serial_frame.h"

struct entry {
	struct entry *next;
	uint8_t type;
	uint32_t seq;
	uint32_t dropped;  /* frames before this one dropped, when it was queued */
	size_t len;
	uint8_t body[];
};

struct serial_sink {
	int fd;
	int wake[2];            /* a pipe: readable once close is requested */
	pthread_t thread;
	pthread_mutex_t mu;
	pthread_cond_t more;    /* an entry was queued, or stop */
	struct entry *head, *tail;
	size_t queued, cap;     /* body bytes queued (and in flight) */
	bool busy;
	bool stop;              /* under mu */
	_Atomic bool finishing; /* close requested: the thread waits at most wait_ms */
	_Atomic bool ended;     /* link failed or close gave up: drop everything */
	_Atomic int wait_ms;
	_Atomic uint32_t offered, sent, dropped;
	_Atomic uint64_t bytes_sent;
	_Atomic int link_err;
	uint8_t *work, *wire;   /* the thread's encoding buffers */
	size_t work_cap, wire_cap;
};

/* Wait until the tty takes bytes: 1 ready (or hung up: the write says how), 0 timed out, 2 close
 * was requested (only while not finishing). A direct ppoll system call: see serial_sink.h. */
static int wait_writable(struct serial_sink *s, bool finishing)
{
	struct pollfd p[2] = { { .fd = s->fd, .events = POLLOUT },
			       { .fd = s->wake[0], .events = POLLIN } };
	int ms = atomic_load(&s->wait_ms);
	struct timespec ts = { ms / 1000, (long)(ms % 1000) * 1000000L };
	long r;

	do
		r = syscall(SYS_ppoll, p, finishing ? 1 : 2, finishing ? &ts : NULL, NULL,
			    (size_t)(_NSIG / 8));
	while (r < 0 && errno == EINTR);
	if (r < 0)
		return 1; /* let the write report the problem */
	if (r == 0)
		return 0;
	if (!finishing && (p[1].revents & POLLIN) && !(p[0].revents & (POLLOUT | POLLHUP | POLLERR)))
		return 2;
	return 1;
}

static bool grow(uint8_t **buf, size_t *cap, size_t need)
{
	uint8_t *b;

	if (*cap >= need)
		return true;
	b = realloc(*buf, need);
	if (!b)
		return false;
	*buf = b;
	*cap = need;
	return true;
}

/* Encode and write one frame; false if it was not sent whole. */
static bool send_entry(struct serial_sink *s, const struct entry *e)
{
	struct sframe f = { .type = e->type, .seq = e->seq, .dropped = e->dropped,
			    .body = e->body, .body_len = e->len };
	size_t off = 0;
	ssize_t n;

	if (atomic_load(&s->ended) ||
	    !grow(&s->work, &s->work_cap, SFRAME_OVERHEAD + e->len) ||
	    !grow(&s->wire, &s->wire_cap, sframe_max_wire(e->len)))
		return false;
	n = sframe_encode(&f, s->work, s->work_cap, s->wire, s->wire_cap);
	if (n < 0)
		return false;
	while (off < (size_t)n) {
		ssize_t w = write(s->fd, s->wire + off, (size_t)n - off);
		int r;

		if (w > 0) {
			off += (size_t)w;
			atomic_fetch_add(&s->bytes_sent, (uint64_t)w);
			continue;
		}
		if (w < 0 && errno == EINTR)
			continue;
		if (w == 0 || errno != EAGAIN) {
			atomic_store(&s->link_err, w == 0 ? -EIO : -errno);
			atomic_store(&s->ended, true);
			return false;
		}
		r = wait_writable(s, atomic_load(&s->finishing));
		if (r == 0) { /* closing, and no progress for wait_ms: give up */
			atomic_store(&s->ended, true);
			return false;
		}
		if (r == 2)
			atomic_store(&s->finishing, true);
	}
	return true;
}

static void *sink_main(void *arg)
{
	struct serial_sink *s = arg;

	pthread_mutex_lock(&s->mu);
	for (;;) {
		struct entry *e;

		while (!s->head && !s->stop)
			pthread_cond_wait(&s->more, &s->mu);
		e = s->head;
		if (!e)
			break;
		s->head = e->next;
		if (!s->head)
			s->tail = NULL;
		s->busy = true;
		pthread_mutex_unlock(&s->mu);
		if (send_entry(s, e))
			atomic_fetch_add(&s->sent, 1);
		else
			atomic_fetch_add(&s->dropped, 1);
		pthread_mutex_lock(&s->mu);
		s->queued -= e->len;
		s->busy = false;
		free(e);
	}
	pthread_mutex_unlock(&s->mu);
	return NULL;
}

/* Raw mode, 8N1, no flow control, baud both ways. */
static int set_raw(int fd, speed_t speed)
{
	struct termios t;

	if (tcgetattr(fd, &t) < 0)
		return -errno;
	cfmakeraw(&t);
	t.c_cflag |= CLOCAL | CREAD;
	t.c_cflag &= ~(tcflag_t)(CSTOPB | PARENB | CRTSCTS);
	t.c_iflag &= ~(tcflag_t)(IXON | IXOFF | IXANY);
	if (cfsetospeed(&t, speed) < 0 || cfsetispeed(&t, speed) < 0)
		return -errno;
	if (tcsetattr(fd, TCSANOW, &t) < 0)
		return -errno;
	return 0;
}

static void sink_free(struct serial_sink *s)
{
	if (s->fd >= 0)
		close(s->fd);
	if (s->wake[0] >= 0)
		close(s->wake[0]);
	if (s->wake[1] >= 0)
		close(s->wake[1]);
	free(s->work);
	free(s->wire);
	free(s);
}

int serial_sink_open(const char *path, unsigned int baud, size_t queue_bytes,
		     struct serial_sink **out)
{
	static const uint8_t zero;
	struct serial_sink *s;
	speed_t speed;
	int err;

	*out = NULL;
	if (serial_baud_speed(baud, &speed) < 0)
		return -EINVAL;
	s = calloc(1, sizeof(*s));
	if (!s)
		return -ENOMEM;
	s->wake[0] = s->wake[1] = -1;
	s->cap = queue_bytes ? queue_bytes : SERIAL_QUEUE_MIN_BYTES;
	atomic_init(&s->wait_ms, SERIAL_CLOSE_WAIT_MS);
	s->fd = open(path, O_WRONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
	err = s->fd < 0 ? -errno : 0;
	if (!err && !isatty(s->fd))
		err = -ENOTTY;
	if (!err)
		err = set_raw(s->fd, speed);
	if (!err && pipe2(s->wake, O_NONBLOCK | O_CLOEXEC) < 0)
		err = -errno;
	if (err) {
		sink_free(s);
		return err;
	}
	if (write(s->fd, &zero, 1) < 0) {
		/* best effort: it only ends a receiver's partial bytes */
	}
	pthread_mutex_init(&s->mu, NULL);
	pthread_cond_init(&s->more, NULL);
	err = -pthread_create(&s->thread, NULL, sink_main, s);
	if (err) {
		pthread_cond_destroy(&s->more);
		pthread_mutex_destroy(&s->mu);
		sink_free(s);
		return err;
	}
	*out = s;
	return 0;
}

int serial_sink_send(struct serial_sink *s, uint8_t type, const uint8_t *body, size_t len)
{
	uint32_t seq = atomic_fetch_add(&s->offered, 1);
	struct entry *e;
	int err = 0;

	if (atomic_load(&s->ended)) {
		atomic_fetch_add(&s->dropped, 1);
		return -ENOBUFS;
	}
	e = malloc(sizeof(*e) + len);
	if (!e) {
		atomic_fetch_add(&s->dropped, 1);
		return -ENOMEM;
	}
	*e = (struct entry){ .type = type, .seq = seq, .len = len };
	memcpy(e->body, body, len);
	pthread_mutex_lock(&s->mu);
	if ((s->head || s->busy) && s->queued + len > s->cap) {
		err = -ENOBUFS;
		atomic_fetch_add(&s->dropped, 1);
	} else {
		e->dropped = atomic_load(&s->dropped);
		if (s->tail)
			s->tail->next = e;
		else
			s->head = e;
		s->tail = e;
		s->queued += len;
		pthread_cond_signal(&s->more);
	}
	pthread_mutex_unlock(&s->mu);
	if (err)
		free(e);
	return err;
}

uint32_t serial_sink_dropped(const struct serial_sink *s)
{
	return atomic_load(&s->dropped);
}

void serial_sink_stats(const struct serial_sink *s, struct serial_sink_stats *st)
{
	*st = (struct serial_sink_stats){ .offered = atomic_load(&s->offered),
					  .sent = atomic_load(&s->sent),
					  .bytes_sent = atomic_load(&s->bytes_sent),
					  .dropped = atomic_load(&s->dropped),
					  .link_err = atomic_load(&s->link_err) };
}

int serial_sink_close(struct serial_sink *s, int wait_ms, struct serial_sink_stats *st)
{
	static const uint8_t one = 1;
	struct serial_sink_stats last;

	pthread_mutex_lock(&s->mu);
	atomic_store(&s->wait_ms, wait_ms);
	atomic_store(&s->finishing, true);
	s->stop = true;
	pthread_cond_signal(&s->more);
	pthread_mutex_unlock(&s->mu);
	if (write(s->wake[1], &one, 1) < 0) {
		/* the pipe is empty and ours: cannot fail; and the flag is set anyway */
	}
	pthread_join(s->thread, NULL);
	pthread_cond_destroy(&s->more);
	pthread_mutex_destroy(&s->mu);
	serial_sink_stats(s, &last);
	if (st)
		*st = last;
	sink_free(s);
	return last.link_err;
}
