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
 *   records (u64 length + bytes); every integer little-endian. Its MessageIndex records
 * (opcode 0x07: channel u16, then (log_time u64, offset u64) pairs, u32-length-prefixed)
 * follow it, one per channel in ascending channel order, each sorted by log time (a
 * stable sort: equal times keep the records' order), built here from the Message records
 * (opcode 0x05: channel at +9, log_time at +15) of the chunk.
 *
 * On the channels the caller names (a cdr message whose body starts with its sample time
 * t, float64, at +35) the thread also sets each message's log_time and publish_time from
 * t, as pendhil.log.record.tickblock.log_times does: start_ns + round(t * 1e9), half to
 * even, a NaN or infinite t at the session start, clipped to +-9e18 ns, none before 0. It
 * works on its own copy of the records: the caller's stay as they are.
 */
#if defined(__linux__) && !defined(_GNU_SOURCE)
#define _GNU_SOURCE /* SCHED_BATCH */
#endif
#include "chunkwriter.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#if defined(_WIN32)
/* no writer thread on Windows: the recording thread writes (pcw_open gives NULL) */
int pcw_version(void) { return PCW_VERSION; }
pcw *pcw_open(int fd, int level, int fsync) { (void)fd; (void)level; (void)fsync; return NULL; }
int pcw_submit(pcw *w, const uint8_t *r, uint64_t rl, uint32_t crc, int64_t s, uint64_t m) {
    (void)w; (void)r; (void)rl; (void)crc; (void)s; (void)m;
    return -1;
}
int pcw_result(pcw *w, int block, uint64_t *out) { (void)w; (void)block; (void)out; return -1; }
void pcw_close(pcw *w) { (void)w; }
#else

#include <dlfcn.h>
#include <pthread.h>
#include <sched.h>
#include <semaphore.h>
#include <signal.h>
#include <sys/uio.h>
#include <time.h>
#include <unistd.h>

/* the zstd and zlib functions used: their stable ABI (zstd.h, zlib.h) */
typedef void *(*zstd_create_fn)(void);
typedef size_t (*zstd_free_fn)(void *);
typedef size_t (*zstd_compress_fn)(void *, void *, size_t, const void *, size_t, int);
typedef size_t (*zstd_bound_fn)(size_t);
typedef unsigned (*zstd_iserror_fn)(size_t);
typedef unsigned long (*crc32_fn)(unsigned long, const unsigned char *, unsigned int);

#define HEAD_LEN 53 /* opcode, length, times, size, crc, "zstd", records length */
#define MAX_CHANNELS 256 /* distinct channels in one chunk */

typedef struct {
    uint64_t t, off;
} entry; /* one message: log time, offset in the records */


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
    uint8_t *dst;
    size_t dst_cap;
    entry *ent; /* the messages by channel, then as many for the merge sort's room */
    size_t ent_cap;
    uint8_t *idx; /* the MessageIndex records */
    size_t idx_cap;
    uint8_t *rec; /* the job's records, its log times set (the caller's are left alone) */
    size_t rec_cap;
    pthread_t thread;
    /* Hand-over (see pcw_result): three counters (atomic) and two semaphores. A job is
     * run by whoever claims it first: the thread, or the caller when it needs the
     * result and the thread has not begun (its core asleep, or the scheduler keeping it
     * on the caller's core: then the caller writes the chunk itself, as it would without
     * the thread). A post nobody waited for leaves a semaphore counted: the waits
     * re-check their counter, so it costs one turn. */
    uint64_t posted;   /* jobs submitted (the caller writes it) */
    uint64_t claimed;  /* jobs begun, by the thread or the caller (compare-and-swap) */
    uint64_t finished; /* jobs written */
    int caller_cpu;    /* the caller's core at the last submit (-1: unknown) */
    int stop;          /* set before the last post of ready */
    sem_t ready;       /* posted moved (or stop) */
    sem_t done;        /* finished moved (by the thread) */
    int busy;          /* a job submitted and not collected (the caller's side only) */
    /* the job */
    const uint8_t *records;
    uint64_t records_len;
    uint32_t crc_in;
    int64_t start_ns;
    uint64_t time_channels; /* bit c: set channel c's log times from t */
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
static uint32_t crc_of(uint32_t crc, const uint8_t *p, uint64_t n) {
    while (n) {
        unsigned int k = n > (1u << 30) ? (1u << 30) : (unsigned int)n;
        crc = (uint32_t)libs.crc32(crc, p, k);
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

static uint64_t get_u64(const uint8_t *p) {
    uint64_t v = 0;
    for (int i = 7; i >= 0; i--) v = (v << 8) | p[i];
    return v;
}

static int grow(void **buf, size_t *cap, size_t need, size_t size) {
    if (need <= *cap) return 0;
    void *p = realloc(*buf, need * size);
    if (!p) return ENOMEM;
    *buf = p;
    *cap = need;
    return 0;
}

/* a stable sort of n entries by time (bottom-up merge through tmp); where they end */
static entry *sort_by_time(entry *a, entry *tmp, size_t n) {
    for (size_t width = 1; width < n; width *= 2) {
        for (size_t lo = 0; lo < n; lo += 2 * width) {
            size_t mid = lo + width < n ? lo + width : n;
            size_t hi = lo + 2 * width < n ? lo + 2 * width : n;
            size_t i = lo, j = mid, k = lo;
            while (i < mid && j < hi) tmp[k++] = a[j].t < a[i].t ? a[j++] : a[i++];
            while (i < mid) tmp[k++] = a[i++];
            while (j < hi) tmp[k++] = a[j++];
        }
        entry *x = a;
        a = tmp;
        tmp = x;
    }
    return a;
}

/* log_time = publish_time = start_ns + round(t * 1e9) of each message on the named
 * channels, in w->rec (a copy of the records, whole records already checked) */
static void set_times(pcw *w) {
    uint8_t *r = w->rec;
    uint64_t len = w->records_len;
    for (uint64_t pos = 0; pos < len; pos += 9 + get_u64(r + pos + 1)) {
        if (r[pos] != 0x05 || get_u64(r + pos + 1) < 22 + 4 + 8) continue;
        uint16_t c = (uint16_t)(r[pos + 9] | (r[pos + 10] << 8));
        if (c >= 64 || !((w->time_channels >> c) & 1)) continue;
        uint64_t bits = get_u64(r + pos + 35);
        double t;
        memcpy(&t, &bits, sizeof t);
        double ns = t * 1e9;
        if (!isfinite(ns)) ns = 0.0;
        ns = nearbyint(ns);
        if (ns > 9e18) ns = 9e18;
        if (ns < -9e18) ns = -9e18;
        /* the sum as numpy's int64 takes it (wrapping past 2^63), then none below 0 */
        int64_t v = (int64_t)((uint64_t)(int64_t)ns + (uint64_t)w->start_ns);
        if (v < 0) v = 0;
        put_u64(r + pos + 15, (uint64_t)v);
        put_u64(r + pos + 23, (uint64_t)v);
    }
}

/* The chunk's MessageIndex records into w->idx (*idx_len bytes), its first and last log
 * time (0, 0 without messages); 0, EINVAL for records that are not whole MCAP records,
 * or ENOMEM. */
static int build_index(pcw *w, uint64_t *t0, uint64_t *t1, size_t *idx_len) {
    const uint8_t *r = w->records;
    if (w->time_channels) { /* its own copy: the log times are set in it */
        if (grow((void **)&w->rec, &w->rec_cap, w->records_len ? w->records_len : 1, 1))
            return ENOMEM;
        memcpy(w->rec, w->records, w->records_len);
        r = w->rec;
    }
    uint64_t len = w->records_len, pos = 0;
    uint16_t ch[MAX_CHANNELS];
    size_t count[MAX_CHANNELS], first[MAX_CHANNELS], nch = 0, n = 0;
    while (pos < len) { /* pass 1: the channels (sorted) and their counts */
        if (len - pos < 9) return EINVAL;
        uint64_t rl = get_u64(r + pos + 1);
        if (rl > len - pos - 9) return EINVAL;
        if (r[pos] == 0x05) {
            if (rl < 22) return EINVAL;
            uint16_t c = (uint16_t)(r[pos + 9] | (r[pos + 10] << 8));
            size_t k = 0;
            while (k < nch && ch[k] < c) k++;
            if (k == nch || ch[k] != c) {
                if (nch == MAX_CHANNELS) return EINVAL;
                memmove(ch + k + 1, ch + k, (nch - k) * sizeof ch[0]);
                memmove(count + k + 1, count + k, (nch - k) * sizeof count[0]);
                ch[k] = c;
                count[k] = 0;
                nch++;
            }
            count[k]++;
            n++;
        }
        pos += 9 + rl;
    }
    if (w->time_channels) set_times(w);
    if (grow((void **)&w->ent, &w->ent_cap, n ? 2 * n : 1, sizeof(entry))) return ENOMEM;
    entry *tmp = w->ent + n;
    size_t need = 0, fill[MAX_CHANNELS];
    for (size_t k = 0; k < nch; k++) {
        first[k] = fill[k] = need ? fill[k - 1] + count[k - 1] : 0;
        need += 15 + 16 * count[k];
    }
    if (grow((void **)&w->idx, &w->idx_cap, need ? need : 1, 1)) return ENOMEM;
    uint64_t lo = UINT64_MAX, hi = 0;
    for (pos = 0; pos < len; pos += 9 + get_u64(r + pos + 1)) { /* pass 2: the entries */
        if (r[pos] != 0x05) continue;
        uint16_t c = (uint16_t)(r[pos + 9] | (r[pos + 10] << 8));
        size_t k = 0;
        while (ch[k] != c) k++;
        uint64_t t = get_u64(r + pos + 15);
        w->ent[fill[k]++] = (entry){t, pos};
        if (t < lo) lo = t;
        if (t > hi) hi = t;
    }
    uint8_t *o = w->idx;
    for (size_t k = 0; k < nch; k++) {
        entry *e = w->ent + first[k];
        size_t m = count[k], sorted = 1;
        for (size_t i = 1; i < m && sorted; i++) sorted = e[i - 1].t <= e[i].t;
        if (!sorted) e = sort_by_time(e, tmp + first[k], m);
        o[0] = 0x07;
        put_u64(o + 1, 6 + 16 * (uint64_t)m);
        o[9] = (uint8_t)ch[k];
        o[10] = (uint8_t)(ch[k] >> 8);
        put_u32(o + 11, (uint32_t)(16 * m));
        o += 15;
        for (size_t i = 0; i < m; i++, o += 16) {
            put_u64(o, e[i].t);
            put_u64(o + 8, e[i].off);
        }
    }
    *t0 = n ? lo : 0;
    *t1 = n ? hi : 0;
    *idx_len = need;
    return 0;
}

static void run_job(pcw *w) {
    uint64_t *out = w->result;
    memset(out, 0, sizeof(w->result));
    uint64_t t0, t1;
    size_t idx_len;
    int bad = build_index(w, &t0, &t1, &idx_len);
    if (bad) {
        out[PCW_ERRNO] = (uint64_t)bad;
        return;
    }
    const uint8_t *records = w->time_channels ? w->rec : w->records;
    size_t need = libs.bound((size_t)w->records_len);
    if (need > w->dst_cap) {
        uint8_t *dst = realloc(w->dst, need);
        if (!dst) {
            out[PCW_ERRNO] = ENOMEM;
            return;
        }
        w->dst = dst;
        w->dst_cap = need;
    }
    size_t clen = libs.compress(w->cctx, w->dst, w->dst_cap, records, (size_t)w->records_len,
                                w->level);
    if (libs.iserror(clen)) {
        out[PCW_ERRNO] = EIO;
        return;
    }
    uint8_t head[HEAD_LEN];
    head[0] = 0x06;
    put_u64(head + 1, (uint64_t)(HEAD_LEN - 9) + clen);
    put_u64(head + 9, t0);
    put_u64(head + 17, t1);
    put_u64(head + 25, w->records_len);
    put_u32(head + 33, crc_of(0, records, w->records_len));
    put_u32(head + 37, 4);
    memcpy(head + 41, "zstd", 4);
    put_u64(head + 45, clen);
    struct iovec iov[3] = {{head, HEAD_LEN}, {w->dst, clen}, {w->idx, idx_len}};
    int err = write_all(w->fd, iov, idx_len ? 3 : 2);
    if (!err && w->fsync && fsync(w->fd) != 0) err = errno ? errno : EIO;
    out[PCW_ERRNO] = (uint64_t)err;
    out[PCW_WRITTEN] = HEAD_LEN + clen + idx_len;
    out[PCW_COMPRESSED] = clen;
    uint32_t crc = crc_of(w->crc_in, head, HEAD_LEN);
    crc = crc_of(crc, w->dst, clen);
    out[PCW_CRC] = crc_of(crc, w->idx, idx_len);
    out[PCW_T0] = t0;
    out[PCW_T1] = t1;
    out[PCW_INDEX_LEN] = idx_len;
}

static void sem_take(sem_t *s) {
    while (sem_wait(s) != 0 && errno == EINTR) {
    }
}

/* the thread waits this long awake for the next job (a halted core took longer to wake
 * than a job takes), but only on another core than the caller's */
#define WORKER_SPIN_NS 400000L
/* the caller this long for a job the thread is writing, before it sleeps */
#define CALLER_SPIN_NS 50000L

static void cpu_relax(void) {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#elif defined(__aarch64__)
    __asm__ __volatile__("yield");
#endif
}

static int64_t now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000L + ts.tv_nsec;
}

static uint64_t load(const uint64_t *v) { return __atomic_load_n(v, __ATOMIC_ACQUIRE); }

static int this_cpu(void) {
#if defined(__linux__)
    return sched_getcpu();
#else
    return -1;
#endif
}

/* until *counter differs from old (or *stop): awake for spin_ns (not on the core
 * `avoid_cpu`, where spinning would take the time of the thread it waits for), then
 * asleep on sem */
static void await_change(const uint64_t *counter, uint64_t old, const int *stop, sem_t *sem,
                         long spin_ns, const int *avoid_cpu) {
    int64_t end = now_ns() + spin_ns;
    for (int k = 0; load(counter) == old && !__atomic_load_n(stop, __ATOMIC_ACQUIRE); k++) {
        cpu_relax();
        if ((k & 63) == 63) {
            int avoid = __atomic_load_n(avoid_cpu, __ATOMIC_RELAXED);
            if (now_ns() > end || (avoid >= 0 && this_cpu() == avoid)) break;
        }
    }
    while (load(counter) == old && !__atomic_load_n(stop, __ATOMIC_ACQUIRE)) sem_take(sem);
}

/* claim job n (from n - 1 claimed): 1 if this side runs it */
static int claim(pcw *w, uint64_t n) {
    uint64_t expect = n - 1;
    return __atomic_compare_exchange_n(&w->claimed, &expect, n, 0, __ATOMIC_ACQ_REL,
                                       __ATOMIC_ACQUIRE);
}

static void *worker(void *arg) {
    pcw *w = arg;
#ifdef SCHED_BATCH
    /* never preempt the recording thread when woken: a SCHED_OTHER thread woken by
     * sem_post ran on the poster's core ahead of it (the recording thread then waited
     * the whole compression out inside sem_post: the default run's ticks took 9.2 ms
     * against 8.7 ms writing them itself); a batch thread waits its turn (and the
     * affinity below keeps it off that core) */
    struct sched_param sp;
    memset(&sp, 0, sizeof sp);
    pthread_setschedparam(pthread_self(), SCHED_BATCH, &sp);
#endif
    uint64_t seen = 0;
#if defined(__linux__)
    /* off the caller's core where there is another (a scheduler packing threads onto
     * few cores, as this project's VM does, kept the thread behind the caller) */
    int home = __atomic_load_n(&w->caller_cpu, __ATOMIC_RELAXED);
    cpu_set_t set;
    if (home >= 0 && pthread_getaffinity_np(pthread_self(), sizeof set, &set) == 0 &&
        CPU_ISSET(home, &set) && CPU_COUNT(&set) > 1) {
        CPU_CLR(home, &set);
        pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    }
#endif
    for (;;) {
        await_change(&w->posted, seen, &w->stop, &w->ready, WORKER_SPIN_NS, &w->caller_cpu);
        if (__atomic_load_n(&w->stop, __ATOMIC_ACQUIRE)) break; /* w is this thread's */
        seen = load(&w->posted);
        if (!claim(w, seen)) continue; /* the caller took it */
        run_job(w);
        w->result[PCW_BY_THREAD] = 1;
        __atomic_store_n(&w->finished, seen, __ATOMIC_RELEASE);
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
    if (w->cctx) libs.zfree(w->cctx);
    free(w->ent);
    free(w->idx);
    free(w->rec);
    free(w->dst);
    free(w);
}

pcw *pcw_open(int fd, int level, int fsync) {
    pthread_once(&libs.once, load_libs);
    if (!libs.ok) return NULL;
    pcw *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    w->fd = fd;
    w->caller_cpu = this_cpu();
    w->level = level;
    w->fsync = fsync;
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

int pcw_submit(pcw *w, const uint8_t *records, uint64_t records_len, uint32_t crc,
               int64_t start_ns, uint64_t time_channels) {
    if (w->busy) return -1;
    w->records = records;
    w->records_len = records_len;
    w->crc_in = crc;
    w->start_ns = start_ns;
    w->time_channels = time_channels;
    w->busy = 1;
    __atomic_store_n(&w->caller_cpu, this_cpu(), __ATOMIC_RELAXED);
    __atomic_store_n(&w->posted, w->posted + 1, __ATOMIC_RELEASE);
    sem_post(&w->ready);
    return 0;
}

int pcw_result(pcw *w, int block, uint64_t *out) {
    if (!w->busy) return -1;
    if (load(&w->finished) != w->posted) {
        if (!block) return 0; /* still writing */
        if (claim(w, w->posted)) { /* not begun: written here, now */
            run_job(w);
            __atomic_store_n(&w->finished, w->posted, __ATOMIC_RELEASE);
        } else {
            static const int never = 0, any = -1;
            await_change(&w->finished, w->posted - 1, &never, &w->done, CALLER_SPIN_NS, &any);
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
    uint64_t out[PCW_RESULT_LEN];
    pcw_result(w, 1, out); /* the job in flight first (its result dropped) */
    pthread_t thread = w->thread;
    __atomic_store_n(&w->stop, 1, __ATOMIC_RELEASE);
    sem_post(&w->ready); /* w is the thread's from here on */
    pthread_detach(thread);
}
#endif
