/* rec_writer.c - synchronous or threaded output of completed blocks (rec_writer.h). */
#include "rec_writer.h"

#include <errno.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/uio.h>
#include <unistd.h>

/* Writes handed over together (one recw_write, or several queued before the thread ran) go out
 * in one writev() of at most this many buffers. */
#define BATCH_MAX 16

enum op { OP_WRITE, OP_FSYNC, OP_SWITCH };

struct entry {
	struct entry *next;
	enum op op;
	int fd;          /* OP_SWITCH: the new fd */
	size_t len;      /* OP_WRITE: bytes in data */
	uint8_t data[];
};

struct rec_writer {
	int fd;                /* owned by the thread while it runs */
	bool threaded;
	_Atomic int err;       /* sticky first error */
	pthread_t thread;
	pthread_mutex_t mu;
	pthread_cond_t more;   /* an entry was queued, or stop */
	pthread_cond_t idle;   /* the queue became empty and the thread is not busy */
	struct entry *head, *tail;
	size_t queued;         /* bytes of queued (and in-flight) OP_WRITE entries */
	size_t cap;
	bool busy;             /* the thread holds an entry */
	bool stop;
};

/* Write every byte of iov[0..n) (advancing over partial writes); 0 or -errno. */
static int writev_all(int fd, struct iovec *iov, int n)
{
	while (n > 0) {
		ssize_t w = writev(fd, iov, n);

		if (w < 0) {
			if (errno == EINTR)
				continue;
			return -errno;
		}
		if (w == 0)
			return -EIO;
		for (; n > 0 && (size_t)w >= iov->iov_len; iov++, n--)
			w -= (ssize_t)iov->iov_len;
		if (n > 0) {
			iov->iov_base = (uint8_t *)iov->iov_base + w;
			iov->iov_len -= (size_t)w;
		}
	}
	return 0;
}

static int sync_fd(int fd)
{
	/* EINVAL/EROFS: the output is a pipe or special file that cannot be synced (e.g.
	 * /dev/null); there is nothing to make durable, so this is not a failure. */
	if (fsync(fd) < 0 && errno != EINVAL && errno != EROFS)
		return -errno;
	return 0;
}

static void set_err(struct rec_writer *w, int err)
{
	int zero = 0;

	if (err)
		atomic_compare_exchange_strong(&w->err, &zero, err);
}

/* A run of operations (a chain of n entries: either OP_WRITEs, written with one writev, or one
 * other operation), in whichever thread writes. After an error only fd switches are done (so
 * the right fd is closed at the end). */
static void run_ops(struct rec_writer *w, const struct entry *e, int n)
{
	int failed = atomic_load(&w->err);
	struct iovec iov[BATCH_MAX];

	switch (e->op) {
	case OP_WRITE:
		for (int i = 0; i < n; i++, e = e->next)
			iov[i] = (struct iovec){ .iov_base = (void *)e->data, .iov_len = e->len };
		if (!failed)
			set_err(w, writev_all(w->fd, iov, n));
		break;
	case OP_FSYNC:
		if (!failed)
			set_err(w, sync_fd(w->fd));
		break;
	case OP_SWITCH:
		if (!failed)
			set_err(w, sync_fd(w->fd));
		if (close(w->fd) < 0)
			set_err(w, -errno);
		w->fd = e->fd;
		break;
	}
}

static void *writer_main(void *arg)
{
	struct rec_writer *w = arg;

	pthread_mutex_lock(&w->mu);
	for (;;) {
		struct entry *e, *end;
		int n = 1;

		while (!w->head && !w->stop)
			pthread_cond_wait(&w->more, &w->mu);
		e = w->head;
		if (!e)
			break; /* stop, and nothing left */
		end = e;
		if (e->op == OP_WRITE)
			for (; n < BATCH_MAX && end->next && end->next->op == OP_WRITE; n++)
				end = end->next;
		w->head = end->next;
		if (!w->head)
			w->tail = NULL;
		end->next = NULL;
		w->busy = true;
		pthread_mutex_unlock(&w->mu);
		run_ops(w, e, n);
		pthread_mutex_lock(&w->mu);
		while (e) {
			struct entry *next = e->next;

			if (e->op == OP_WRITE)
				w->queued -= e->len;
			free(e);
			e = next;
		}
		w->busy = false;
		if (!w->head)
			pthread_cond_broadcast(&w->idle);
	}
	pthread_mutex_unlock(&w->mu);
	return NULL;
}

struct rec_writer *recw_open(int fd, bool threaded, size_t queue_bytes, int *err)
{
	struct rec_writer *w = calloc(1, sizeof(*w));
	int e;

	if (!w) {
		close(fd);
		*err = -ENOMEM;
		return NULL;
	}
	w->fd = fd;
	w->cap = queue_bytes;
	atomic_init(&w->err, 0);
	if (threaded) {
		pthread_mutex_init(&w->mu, NULL);
		pthread_cond_init(&w->more, NULL);
		pthread_cond_init(&w->idle, NULL);
		e = pthread_create(&w->thread, NULL, writer_main, w);
		if (e) {
			pthread_cond_destroy(&w->idle);
			pthread_cond_destroy(&w->more);
			pthread_mutex_destroy(&w->mu);
			close(fd);
			free(w);
			*err = -e;
			return NULL;
		}
		w->threaded = true;
	}
	*err = 0;
	return w;
}

int recw_error(const struct rec_writer *w)
{
	return atomic_load(&w->err);
}

static void free_chain(struct entry *e)
{
	while (e) {
		struct entry *n = e->next;

		free(e);
		e = n;
	}
}

/* One queue entry: op, its fd (OP_SWITCH) and a copy of len bytes of data (OP_WRITE); NULL
 * when out of memory. */
static struct entry *new_entry(enum op op, int fd, const uint8_t *data, size_t len)
{
	struct entry *e = malloc(sizeof(*e) + len);

	if (!e)
		return NULL;
	*e = (struct entry){ .op = op, .fd = fd, .len = len };
	if (len)
		memcpy(e->data, data, len);
	return e;
}

/* Queue entries first..last (a linked chain) holding bytes of writes. */
static int enqueue(struct rec_writer *w, struct entry *first, struct entry *last, size_t bytes)
{
	int err;

	pthread_mutex_lock(&w->mu);
	err = atomic_load(&w->err);
	if (!err && bytes && (w->head || w->busy) && w->queued + bytes > w->cap)
		err = -ENOBUFS;
	if (!err) {
		if (w->tail)
			w->tail->next = first;
		else
			w->head = first;
		w->tail = last;
		w->queued += bytes;
		pthread_cond_signal(&w->more);
	}
	pthread_mutex_unlock(&w->mu);
	if (err)
		free_chain(first);
	return err;
}

int recw_write(struct rec_writer *w, const uint8_t *const bufs[], const size_t lens[],
	       unsigned int n, bool then_fsync)
{
	struct entry *first = NULL, *last = NULL;
	size_t total = 0;
	int err = recw_error(w);

	if (err)
		return err;
	if (!w->threaded) {
		for (unsigned int i = 0; i < n && !err; i += BATCH_MAX) {
			struct iovec iov[BATCH_MAX];
			unsigned int k = n - i < BATCH_MAX ? n - i : BATCH_MAX;

			for (unsigned int j = 0; j < k; j++)
				iov[j] = (struct iovec){ .iov_base = (void *)bufs[i + j],
							 .iov_len = lens[i + j] };
			err = writev_all(w->fd, iov, (int)k);
		}
		if (!err && then_fsync)
			err = sync_fd(w->fd);
		set_err(w, err);
		return recw_error(w);
	}
	for (unsigned int i = 0; i <= n; i++) {
		struct entry *e;

		if (i == n && !then_fsync)
			break;
		e = i < n ? new_entry(OP_WRITE, -1, bufs[i], lens[i]) : new_entry(OP_FSYNC, -1, NULL, 0);
		if (!e) {
			free_chain(first);
			return -ENOMEM;
		}
		if (last)
			last->next = e;
		else
			first = e;
		last = e;
		total += e->len;
	}
	return first ? enqueue(w, first, last, total) : 0;
}

static int queue_op(struct rec_writer *w, enum op op, int fd)
{
	struct entry *e = new_entry(op, fd, NULL, 0);

	return e ? enqueue(w, e, e, 0) : -ENOMEM;
}

int recw_fsync(struct rec_writer *w)
{
	int err = recw_error(w);

	if (err)
		return err;
	if (w->threaded)
		return queue_op(w, OP_FSYNC, -1);
	set_err(w, sync_fd(w->fd));
	return recw_error(w);
}

int recw_switch(struct rec_writer *w, int new_fd)
{
	struct entry e = { .op = OP_SWITCH, .fd = new_fd };
	int err;

	if (!w->threaded) {
		run_ops(w, &e, 1);
		return recw_error(w);
	}
	err = queue_op(w, OP_SWITCH, new_fd);
	if (err) {
		/* Not queued (no memory, or a sticky error): do it here once the thread is idle, so
		 * the switch still happens and the right fd is closed at the end. */
		recw_wait(w);
		run_ops(w, &e, 1);
	}
	return recw_error(w);
}

int recw_wait(struct rec_writer *w)
{
	if (w->threaded) {
		pthread_mutex_lock(&w->mu);
		while (w->head || w->busy)
			pthread_cond_wait(&w->idle, &w->mu);
		pthread_mutex_unlock(&w->mu);
	}
	return recw_error(w);
}

int recw_close(struct rec_writer *w)
{
	int err;

	if (w->threaded) {
		pthread_mutex_lock(&w->mu);
		w->stop = true;
		pthread_cond_signal(&w->more);
		pthread_mutex_unlock(&w->mu);
		pthread_join(w->thread, NULL);
		pthread_cond_destroy(&w->idle);
		pthread_cond_destroy(&w->more);
		pthread_mutex_destroy(&w->mu);
	}
	if (close(w->fd) < 0)
		set_err(w, -errno);
	err = recw_error(w);
	free(w);
	return err;
}
