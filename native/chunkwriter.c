/* pendhil's chunk writer thread (chunkwriter.h): CRC-32 of the records, zstd, the MCAP
 * chunk record's head, one writev of head + compressed records + message indexes, the
 * data section's CRC-32 carried on.
 *
 * Why a thread of its own: in a co-simulation the recording thread compresses and writes
 * ~3 MB per 8 s session, 4 ms that a second core can take; a Python thread could not,
 * since it needs the GIL between its calls, which the recording thread holds (measured:
 * no gain). zstd and crc32 come from the system's libzstd and libz, loaded at run time
 * (no header or library is needed to build this file): where they are missing pcw_open
 * returns NULL and pendhil compresses in the recording thread as before.
 *
 * The chunk record is laid out as the MCAP specification's Chunk (opcode 0x06):
 *   opcode u8, length u64, message_start_time u64, message_end_time u64,
 *   uncompressed_size u64, uncompressed_crc u32, compression string ("zstd"),
 *   records (u64 length + bytes); every integer little-endian.
 */
#include "chunkwriter.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

#if defined(_WIN32)
/* no writer thread on Windows: the recording thread writes (pcw_open gives NULL) */
int pcw_version(void) { return PCW_VERSION; }
pcw *pcw_open(int fd, int level, int fsync) { (void)fd; (void)level; (void)fsync; return NULL; }
int pcw_submit(pcw *w, const uint8_t *r, uint64_t rl, const uint8_t *i, uint64_t il,
               uint64_t t0, uint64_t t1, uint32_t crc) {
    (void)w; (void)r; (void)rl; (void)i; (void)il; (void)t0; (void)t1; (void)crc;
    return -1;
}
int pcw_result(pcw *w, int block, uint64_t *out) { (void)w; (void)block; (void)out; return -1; }
void pcw_close(pcw *w) { (void)w; }
#else

#include <dlfcn.h>
#include <pthread.h>
#include <semaphore.h>
#include <signal.h>
#include <sys/uio.h>
#include <unistd.h>

/* the zstd and zlib functions used: their stable ABI (zstd.h, zlib.h) */
typedef void *(*zstd_create_fn)(void);
typedef size_t (*zstd_free_fn)(void *);
typedef size_t (*zstd_compress_fn)(void *, void *, size_t, const void *, size_t, int);
typedef size_t (*zstd_bound_fn)(size_t);
typedef unsigned (*zstd_iserror_fn)(size_t);
typedef unsigned long (*crc32_fn)(unsigned long, const unsigned char *, unsigned int);

#define HEAD_LEN 53 /* opcode, length, times, size, crc, "zstd", records length */


/* the libraries' functions, loaded once per process (never unloaded: a session's end
 * does not pay for unmapping them) */
static struct {
    pthread_once_t once;
    int ok;
    zstd_create_fn create;
    zstd_free_fn zfree;
    zstd_compress_fn compress;
    zstd_bound_fn bound;
    zstd_iserror_fn iserror;
    crc32_fn crc32;
} libs = {PTHREAD_ONCE_INIT, 0, NULL, NULL, NULL, NULL, NULL, NULL};

struct pcw {
    int fd, level, fsync;
    void *cctx;
    zstd_free_fn zfree;
    zstd_compress_fn compress;
    zstd_bound_fn bound;
    zstd_iserror_fn iserror;
    crc32_fn crc32;
    uint8_t *dst;
    size_t dst_cap;
    pthread_t thread;
    /* semaphores, not a mutex: the caller never waits on a lock that a preempted writer
     * thread holds (on a loaded 2-core machine that cost milliseconds per chunk) */
    sem_t ready; /* a job (or stop) for the thread */
    sem_t done;  /* the job is written */
    int busy;    /* a job submitted and not collected (the caller's side only) */
    int stop;    /* set before the last post of ready */
    /* the job */
    const uint8_t *records, *indexes;
    uint64_t records_len, indexes_len, t0, t1;
    uint32_t crc_in;
    uint64_t result[PCW_RESULT_LEN];
};

int pcw_version(void) { return PCW_VERSION; }

static void release(pcw *w);

static void put_u64(uint8_t *p, uint64_t v) {
    for (int i = 0; i < 8; i++) p[i] = (uint8_t)(v >> (8 * i));
}

static void put_u32(uint8_t *p, uint32_t v) {
    for (int i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i));
}

/* CRC-32 of a buffer of any length (zlib's crc32 takes an unsigned int length) */
static uint32_t crc_of(const pcw *w, uint32_t crc, const uint8_t *p, uint64_t n) {
    while (n) {
        unsigned int k = n > (1u << 30) ? (1u << 30) : (unsigned int)n;
        crc = (uint32_t)w->crc32(crc, p, k);
        p += k;
        n -= k;
    }
    return crc;
}

/* every byte of the three pieces, in order: 0 or an errno */
static int write_all(int fd, struct iovec *iov, int n) {
    while (n > 0) {
        ssize_t k = writev(fd, iov, n);
        if (k < 0) {
            if (errno == EINTR) continue;
            return errno ? errno : EIO;
        }
        if (k == 0) return ENOSPC;
        while (n > 0 && (size_t)k >= iov->iov_len) {
            k -= (ssize_t)iov->iov_len;
            iov++;
            n--;
        }
        if (n > 0) {
            iov->iov_base = (uint8_t *)iov->iov_base + k;
            iov->iov_len -= (size_t)k;
        }
    }
    return 0;
}

static void run_job(pcw *w) {
    uint64_t *out = w->result;
    memset(out, 0, sizeof(w->result));
    size_t need = w->bound((size_t)w->records_len);
    if (need > w->dst_cap) {
        uint8_t *dst = realloc(w->dst, need);
        if (!dst) {
            out[PCW_ERRNO] = ENOMEM;
            return;
        }
        w->dst = dst;
        w->dst_cap = need;
    }
    size_t clen = w->compress(w->cctx, w->dst, w->dst_cap, w->records,
                              (size_t)w->records_len, w->level);
    if (w->iserror(clen)) {
        out[PCW_ERRNO] = EIO;
        return;
    }
    uint8_t head[HEAD_LEN];
    head[0] = 0x06;
    put_u64(head + 1, (uint64_t)(HEAD_LEN - 9) + clen);
    put_u64(head + 9, w->t0);
    put_u64(head + 17, w->t1);
    put_u64(head + 25, w->records_len);
    put_u32(head + 33, crc_of(w, 0, w->records, w->records_len));
    put_u32(head + 37, 4);
    memcpy(head + 41, "zstd", 4);
    put_u64(head + 45, clen);
    struct iovec iov[3] = {{head, HEAD_LEN}, {w->dst, clen},
                           {(void *)w->indexes, (size_t)w->indexes_len}};
    int err = write_all(w->fd, iov, w->indexes_len ? 3 : 2);
    if (!err && w->fsync && fsync(w->fd) != 0) err = errno ? errno : EIO;
    out[PCW_ERRNO] = (uint64_t)err;
    out[PCW_WRITTEN] = HEAD_LEN + clen + w->indexes_len;
    out[PCW_COMPRESSED] = clen;
    uint32_t crc = crc_of(w, w->crc_in, head, HEAD_LEN);
    crc = crc_of(w, crc, w->dst, clen);
    out[PCW_CRC] = crc_of(w, crc, w->indexes, w->indexes_len);
}

static void sem_take(sem_t *s) {
    while (sem_wait(s) != 0 && errno == EINTR) {
    }
}

static void *worker(void *arg) {
    pcw *w = arg;
    for (;;) {
        sem_take(&w->ready);
        if (w->stop) break; /* pcw_close let go of w: it is this thread's */
        run_job(w);
        sem_post(&w->done);
    }
    sem_destroy(&w->ready);
    sem_destroy(&w->done);
    release(w);
    return NULL;
}

static void *open_lib(const char *const *names) {
    for (; *names; names++) {
        void *h = dlopen(*names, RTLD_NOW | RTLD_LOCAL);
        if (h) return h;
    }
    return NULL;
}

static void load_libs(void) {
    static const char *const zstd_names[] = {"libzstd.so.1", "libzstd.1.dylib", "libzstd.dylib",
                                             NULL};
    static const char *const z_names[] = {"libz.so.1", "libz.1.dylib", "libz.dylib", NULL};
    void *zstd = open_lib(zstd_names), *z = open_lib(z_names);
    if (!zstd || !z) {
        if (zstd) dlclose(zstd);
        if (z) dlclose(z);
        return;
    }
    /* dlsym gives void *; the cast through a union keeps ISO C's object/function split */
    union { void *p; zstd_create_fn f; } create = {dlsym(zstd, "ZSTD_createCCtx")};
    union { void *p; zstd_free_fn f; } zfree = {dlsym(zstd, "ZSTD_freeCCtx")};
    union { void *p; zstd_compress_fn f; } compress = {dlsym(zstd, "ZSTD_compressCCtx")};
    union { void *p; zstd_bound_fn f; } bound = {dlsym(zstd, "ZSTD_compressBound")};
    union { void *p; zstd_iserror_fn f; } iserror = {dlsym(zstd, "ZSTD_isError")};
    union { void *p; crc32_fn f; } crc = {dlsym(z, "crc32")};
    if (!create.p || !zfree.p || !compress.p || !bound.p || !iserror.p || !crc.p) return;
    libs.create = create.f;
    libs.zfree = zfree.f;
    libs.compress = compress.f;
    libs.bound = bound.f;
    libs.iserror = iserror.f;
    libs.crc32 = crc.f;
    libs.ok = 1;
}

static void release(pcw *w) {
    if (w->cctx) w->zfree(w->cctx);
    free(w->dst);
    free(w);
}

pcw *pcw_open(int fd, int level, int fsync) {
    pthread_once(&libs.once, load_libs);
    if (!libs.ok) return NULL;
    pcw *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    w->fd = fd;
    w->level = level;
    w->fsync = fsync;
    w->zfree = libs.zfree;
    w->compress = libs.compress;
    w->bound = libs.bound;
    w->iserror = libs.iserror;
    w->crc32 = libs.crc32;
    w->cctx = libs.create();
    if (!w->cctx) {
        release(w);
        return NULL;
    }
    if (sem_init(&w->ready, 0, 0) != 0) { /* (macOS has no unnamed semaphores) */
        release(w);
        return NULL;
    }
    if (sem_init(&w->done, 0, 0) != 0) {
        sem_destroy(&w->ready);
        release(w);
        return NULL;
    }
    /* the thread starts with every signal blocked: a signal reaches the recording thread,
     * and a write here is never cut short by one */
    sigset_t all, old;
    sigfillset(&all);
    pthread_sigmask(SIG_SETMASK, &all, &old);
    int rc = pthread_create(&w->thread, NULL, worker, w);
    pthread_sigmask(SIG_SETMASK, &old, NULL);
    if (rc != 0) {
        sem_destroy(&w->ready);
        sem_destroy(&w->done);
        release(w);
        return NULL;
    }
    return w;
}

int pcw_submit(pcw *w, const uint8_t *records, uint64_t records_len, const uint8_t *indexes,
               uint64_t indexes_len, uint64_t t0, uint64_t t1, uint32_t crc) {
    if (w->busy) return -1;
    w->records = records;
    w->records_len = records_len;
    w->indexes = indexes;
    w->indexes_len = indexes_len;
    w->t0 = t0;
    w->t1 = t1;
    w->crc_in = crc;
    w->busy = 1;
    sem_post(&w->ready);
    return 0;
}

int pcw_result(pcw *w, int block, uint64_t *out) {
    if (!w->busy) return -1;
    if (block) {
        sem_take(&w->done);
    } else {
        while (sem_trywait(&w->done) != 0) {
            if (errno != EINTR) return 0; /* EAGAIN: still writing */
        }
    }
    memcpy(out, w->result, sizeof(w->result));
    w->busy = 0;
    return 1;
}

/* The thread is told to stop and left to end (detached), freeing the writer itself:
 * joining it waited for its wake-up, 0.05-4 ms on this project's VM at a session's end. */
void pcw_close(pcw *w) {
    if (!w) return;
    if (w->busy) sem_take(&w->done); /* the job in flight first (its result dropped) */
    pthread_t thread = w->thread;
    w->stop = 1;
    sem_post(&w->ready); /* w is the thread's from here on */
    pthread_detach(thread);
}
#endif
