/* pendhil's chunk writer thread: an MCAP chunk compressed, checked and written off the
 * recording thread (see chunkwriter.c; src/pendhil/log/record/chunkthread.py loads it).
 *
 * One job at a time: the caller submits a chunk's message records (the thread builds
 * their message index records), goes on recording the next chunk, and collects the job's result before it
 * submits another or writes anything itself. The thread never touches Python: it takes
 * no GIL, and every signal is blocked in it (they reach the recording thread). One
 * caller at a time (pendhil calls it under the session writer's lock).
 */
#ifndef PENDHIL_CHUNKWRITER_H
#define PENDHIL_CHUNKWRITER_H

#include <stdint.h>

#define PCW_VERSION 4

/* pcw_result's fields (uint64 each) */
#define PCW_ERRNO 0      /* 0, or the errno of the failed write (or ENOMEM, EIO) */
#define PCW_WRITTEN 1    /* bytes written: the chunk record and its message indexes */
#define PCW_COMPRESSED 2 /* bytes of the compressed records */
#define PCW_CRC 3        /* the data section's CRC-32 after the job's bytes */
#define PCW_BY_THREAD 4  /* 1: written by the thread, 0: by the caller (pcw_result) */
#define PCW_T0 5         /* the chunk's first log time (0 without messages) */
#define PCW_T1 6         /* its last log time */
#define PCW_INDEX_LEN 7  /* bytes of its MessageIndex records (in PCW_WRITTEN) */
#define PCW_RESULT_LEN 8

typedef struct pcw pcw;

int pcw_version(void);
/* A writer of file descriptor fd at zstd level `level` (fsync != 0: fsync after each
 * chunk); NULL when the system's libzstd or libz cannot be loaded or no thread starts. */
pcw *pcw_open(int fd, int level, int fsync);
/* Start writing one chunk: its records (whole MCAP records, uncompressed; the Message
 * records among them are indexed) and the data section's CRC-32 so far; the messages on
 * the channels of `time_channels` (bit c: channel c < 64) get their log and publish time
 * from their sample time t (see chunkwriter.c), start_ns the session start. The buffer
 * must stay as it is until the job's result is collected (it is not written to). 0, or
 * -1 when a job is still uncollected (nothing started). Records that are not whole MCAP
 * records fail the job with EINVAL, nothing written. */
int pcw_submit(pcw *w, const uint8_t *records, uint64_t records_len, uint32_t crc,
               int64_t start_ns, uint64_t time_channels);
/* The submitted job's result into out[PCW_RESULT_LEN]: 1 when collected (the writer is
 * free again), 0 when it is still being written (block == 0 only), -1 when no job was
 * submitted. With block != 0 it waits for the job, or writes it itself if the thread
 * has not begun it. */
int pcw_result(pcw *w, int block, uint64_t *out);
/* Wait for a job in flight, then stop the thread: it frees the writer as it ends (w is
 * not to be used again); the fd stays open and is not touched again. */
void pcw_close(pcw *w);

#endif
