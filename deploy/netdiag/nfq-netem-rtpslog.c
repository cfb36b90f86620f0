// nfq-netem-rtpslog: ../../../shared/tools/netem-nfq/nfq-netem.c (same loss and delay, same
// arguments) that, when $NFQ_LOG names a file prefix, also writes one line per packet to
// $NFQ_LOG.<pid>: CLOCK_MONOTONIC seconds, A(ccepted)/D(ropped), IP length, UDP ports and the RTPS
// submessages it carries — id/writer-entity plus, for DATA_FRAG sn/first-fragment/count/sample-size,
// for NACK_FRAG sn/base/bits, for HEARTBEAT first/last, for ACKNACK base/bits. It copies 160 bytes of
// each packet from the kernel (the original copies 24). deploy/netdiag/rtps_breakdown.py reads the
// logs. Diagnostic: it costs CPU per packet, so compare timings only between runs that both log.
// Build: cc -O2 -o nfq-netem nfq-netem-rtpslog.c -lnetfilter_queue -lnfnetlink
#include <arpa/inet.h>
#include <errno.h>
#include <libnetfilter_queue/libnetfilter_queue.h>
#include <linux/netfilter.h>
#include <netinet/ip.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define QCAP (1 << 20)
static uint32_t q_id[QCAP];
static double q_due[QCAP];
static size_t q_head = 0, q_tail = 0;
static double loss = 0, delay_s = 0;
static unsigned long long n_in = 0, n_drop = 0, n_acc = 0, n_frag = 0, n_overflow = 0;
static struct nfq_q_handle* qh;
static FILE* plog = NULL;
static uint32_t rd32(const unsigned char* p, int le) {
  return le ? (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24
            : (uint32_t)p[3] | (uint32_t)p[2] << 8 | (uint32_t)p[1] << 16 | (uint32_t)p[0] << 24;
}
static uint16_t rd16(const unsigned char* p, int le) { return le ? p[0] | p[1] << 8 : p[1] | p[0] << 8; }
// One line per packet: t verdict iplen udplen then submessages id/writerEntity[/extra]
static void log_pkt(const unsigned char* pl, int len, char verdict, double t) {
  if (!plog) return;
  fprintf(plog, "%.6f %c %d", t, verdict, len >= 4 ? ntohs(((const struct iphdr*)pl)->tot_len) : 0);
  if (len < 28) { fputc('\n', plog); return; }
  const struct iphdr* ip = (const struct iphdr*)pl;
  int ihl = ip->ihl * 4;
  if (ip->protocol != 17 || (ntohs(ip->frag_off) & 0x1fff)) { fprintf(plog, " nonudp\n"); return; }
  const unsigned char* u = pl + ihl;
  fprintf(plog, " %u>%u", (u[0] << 8) | u[1], (u[2] << 8) | u[3]);
  const unsigned char* r = u + 8;
  const unsigned char* end = pl + len;
  if (r + 20 > end || memcmp(r, "RTPS", 4) != 0) { fputc('\n', plog); return; }
  const unsigned char* sm = r + 20;
  while (sm + 4 <= end) {
    int id = sm[0], le = sm[1] & 1;
    int n = rd16(sm + 2, le);
    const unsigned char* b = sm + 4;
    switch (id) {
      case 0x15: case 0x16: case 0x07: case 0x06: case 0x12: case 0x13: case 0x08: {
        const unsigned char* w = (id == 0x15 || id == 0x16) ? b + 8 : b + 4;
        if (w + 4 > end) { fprintf(plog, " %02x", id); break; }
        fprintf(plog, " %02x/%02x%02x%02x%02x", id, w[0], w[1], w[2], w[3]);
        if (id == 0x16 && b + 32 <= end)
          fprintf(plog, "/%u/%u/%u/%u", rd32(b + 16, le), rd32(b + 20, le), rd16(b + 24, le), rd32(b + 28, le));
        if (id == 0x15 && b + 20 <= end) fprintf(plog, "/%u", rd32(b + 16, le));
        if (id == 0x12 && b + 24 <= end) fprintf(plog, "/%u/%u/%u", rd32(b + 12, le), rd32(b + 16, le), rd32(b + 20, le));
        if (id == 0x07 && b + 28 <= end) fprintf(plog, "/%u/%u", rd32(b + 12, le), rd32(b + 20, le));
        if (id == 0x06 && b + 20 <= end) fprintf(plog, "/%u/%u", rd32(b + 12, le), rd32(b + 16, le));
        break;
      }
      default: fprintf(plog, " %02x", id);
    }
    if (n == 0) break;
    sm = b + n;
  }
  fputc('\n', plog);
}
static volatile sig_atomic_t stop = 0;
static uint64_t rng = 88172645463325252ULL;

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}
static double urand(void) {
  rng ^= rng << 13;
  rng ^= rng >> 7;
  rng ^= rng << 17;
  return (rng >> 11) * (1.0 / 9007199254740992.0);
}
static void on_sig(int s) { (void)s; stop = 1; }

static int cb(struct nfq_q_handle* q, struct nfgenmsg* m, struct nfq_data* d, void* data) {
  (void)m;
  (void)data;
  struct nfqnl_msg_packet_hdr* ph = nfq_get_msg_packet_hdr(d);
  if (!ph) return 0;
  uint32_t id = ntohl(ph->packet_id);
  ++n_in;
  unsigned char* pl = NULL;
  int len = nfq_get_payload(d, &pl);
  if (len >= 20) {
    const struct iphdr* ip = (const struct iphdr*)pl;
    if (ntohs(ip->frag_off) & 0x3fff) ++n_frag;  // MF set or offset != 0
  }
  const int drop = urand() < loss;
  if (plog && len > 0) log_pkt(pl, len, drop ? 'D' : 'A', now_s());
  if (drop) {
    ++n_drop;
    return nfq_set_verdict(q, id, NF_DROP, 0, NULL);
  }
  if (delay_s <= 0) {
    ++n_acc;
    return nfq_set_verdict(q, id, NF_ACCEPT, 0, NULL);
  }
  if (q_tail - q_head >= QCAP) {
    ++n_overflow;
    ++n_drop;
    return nfq_set_verdict(q, id, NF_DROP, 0, NULL);
  }
  q_id[q_tail % QCAP] = id;
  q_due[q_tail % QCAP] = now_s() + delay_s;
  ++q_tail;
  return 0;
}

static void release_due(void) {
  const double t = now_s();
  while (q_head < q_tail && q_due[q_head % QCAP] <= t) {
    nfq_set_verdict(qh, q_id[q_head % QCAP], NF_ACCEPT, 0, NULL);
    ++n_acc;
    ++q_head;
  }
}

static void write_stats(const char* path) {
  FILE* f = fopen(path, "w");
  if (!f) return;
  fprintf(f, "{\"in\": %llu, \"dropped\": %llu, \"accepted\": %llu, \"fragments\": %llu, \"overflow\": %llu}\n",
          n_in, n_drop, n_acc, n_frag, n_overflow);
  fclose(f);
}

int main(int argc, char** argv) {
  if (argc != 6) {
    fprintf(stderr, "usage: %s QUEUE LOSS DELAY_MS SEED STATSFILE\n", argv[0]);
    return 2;
  }
  const int qnum = atoi(argv[1]);
  loss = atof(argv[2]);
  delay_s = atof(argv[3]) / 1000.0;
  rng ^= strtoull(argv[4], NULL, 10) * 0x9E3779B97F4A7C15ULL;
  const char* stats = argv[5];
  if (getenv("NFQ_LOG") && *getenv("NFQ_LOG")) { char pth[512]; snprintf(pth, sizeof pth, "%s.%d", getenv("NFQ_LOG"), getpid()); plog = fopen(pth, "w"); if (plog) setvbuf(plog, NULL, _IOFBF, 1 << 20); }
  signal(SIGINT, on_sig);
  signal(SIGTERM, on_sig);
  struct nfq_handle* h = nfq_open();
  if (!h) { perror("nfq_open"); return 1; }
  qh = nfq_create_queue(h, qnum, &cb, NULL);
  if (!qh) { perror("nfq_create_queue"); return 1; }
  if (nfq_set_mode(qh, NFQNL_COPY_PACKET, 160) < 0) { perror("nfq_set_mode"); return 1; }
  nfq_set_queue_maxlen(qh, 200000);
  nfnl_rcvbufsiz(nfq_nfnlh(h), 64 << 20);
  const int fd = nfq_fd(h);
  char buf[65536] __attribute__((aligned));
  double last_stats = 0;
  while (!stop) {
    int timeout_ms = 200;
    if (q_head < q_tail) {
      double w = q_due[q_head % QCAP] - now_s();
      timeout_ms = w <= 0 ? 0 : (int)(w * 1000.0) + 1;
      if (timeout_ms > 200) timeout_ms = 200;
    }
    struct pollfd p = {fd, POLLIN, 0};
    int r = poll(&p, 1, timeout_ms);
    if (r > 0 && (p.revents & POLLIN)) {
      for (int k = 0; k < 64; ++k) {
        int rv = recv(fd, buf, sizeof buf, MSG_DONTWAIT);
        if (rv < 0) {
          if (errno == ENOBUFS) { ++n_overflow; continue; }
          break;
        }
        nfq_handle_packet(h, buf, rv);
      }
    }
    release_due();
    if (now_s() - last_stats > 1.0) { write_stats(stats); last_stats = now_s(); }
  }
  // Let whatever is queued through before leaving (the rule is removed first by the caller).
  while (q_head < q_tail) { nfq_set_verdict(qh, q_id[q_head % QCAP], NF_ACCEPT, 0, NULL); ++q_head; ++n_acc; }
  write_stats(stats);
  if (plog) fclose(plog);
  nfq_destroy_queue(qh);
  nfq_close(h);
  return 0;
}
