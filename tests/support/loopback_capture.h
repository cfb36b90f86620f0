// Captures the UDP payloads sent on `lo` to one DDS domain's ports, with an AF_PACKET raw socket
// (needs CAP_NET_RAW: tests skip when Open() says no). A test runs processes while it captures,
// then searches the bytes for what must (or must not) travel in clear.
#pragma once

#include <arpa/inet.h>
#include <linux/if_ether.h>
#include <linux/if_packet.h>
#include <net/if.h>
#include <netinet/ip.h>
#include <netinet/udp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>

namespace atena::testing {

class LoopbackCapture {
 public:
  // Ports of `domain`: Fast DDS's port mapping starts every port of a domain at 7400 + 250·domain.
  explicit LoopbackCapture(int domain) : port_lo_(7400 + 250 * domain), port_hi_(port_lo_ + 250) {}
  ~LoopbackCapture() { Stop(); }

  // "" when capturing, else why not (EPERM without CAP_NET_RAW).
  std::string Open() {
    fd_ = ::socket(AF_PACKET, SOCK_RAW, htons(ETH_P_ALL));
    if (fd_ < 0) return std::string("AF_PACKET socket: ") + std::strerror(errno);
    sockaddr_ll sll{};
    sll.sll_family = AF_PACKET;
    sll.sll_protocol = htons(ETH_P_ALL);
    sll.sll_ifindex = static_cast<int>(if_nametoindex("lo"));
    if (sll.sll_ifindex == 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&sll), sizeof(sll)) != 0)
      return std::string("bind to lo: ") + std::strerror(errno);
    // A 1.8 MB Weights set arrives as a burst of datagrams; the default buffer would drop some.
    int buf = 64 << 20;
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUFFORCE, &buf, sizeof(buf));
    timeval tv{0, 100000};  // lets the thread see stop_
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    thread_ = std::thread([this] { Loop(); });
    return "";
  }

  void Stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  // Every captured payload, concatenated (a pattern split across two datagrams is not found;
  // callers search for several).
  std::string bytes() const {
    std::lock_guard<std::mutex> lock(mu_);
    return bytes_;
  }
  long datagrams() const { return datagrams_.load(); }

 private:
  void Loop() {
    std::string pkt(70000, '\0');
    while (!stop_) {
      sockaddr_ll from{};
      socklen_t from_len = sizeof(from);
      const ssize_t n =
          ::recvfrom(fd_, pkt.data(), pkt.size(), 0, reinterpret_cast<sockaddr*>(&from), &from_len);
      if (n <= 0) continue;
      if (from.sll_pkttype == PACKET_OUTGOING) continue;  // lo shows each datagram twice
      // lo frames carry a 14-byte (all-zero) Ethernet header.
      if (n < 14 + 20 + 8) continue;
      const auto* ip = reinterpret_cast<const iphdr*>(pkt.data() + 14);
      if (ip->version != 4 || ip->protocol != IPPROTO_UDP) continue;
      const size_t ihl = ip->ihl * 4u;
      if (static_cast<size_t>(n) < 14 + ihl + 8) continue;
      const auto* udp = reinterpret_cast<const udphdr*>(pkt.data() + 14 + ihl);
      const int dport = ntohs(udp->dest);
      if (dport < port_lo_ || dport >= port_hi_) continue;
      const size_t off = 14 + ihl + 8;
      std::lock_guard<std::mutex> lock(mu_);
      bytes_.append(pkt.data() + off, static_cast<size_t>(n) - off);
      ++datagrams_;
    }
  }

  const int port_lo_, port_hi_;
  int fd_ = -1;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  mutable std::mutex mu_;
  std::string bytes_;
  std::atomic<long> datagrams_{0};
};

}  // namespace atena::testing
