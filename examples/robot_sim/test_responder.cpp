// robot_sim_test_responder: a minimal stand-in sensor for the simulators'
// self-test. It answers every well-formed robot datagram with a constant
// correction (RSI: <Sen> echoing the IPOC with RKorr X,Y,Z; EGM:
// EgmSensorPathCorr with pathCorr.pos = (0, y, z)), counts what it received,
// and prints a JSON line when no datagram came for --idle-exit-ms.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include <pugixml.hpp>

#include "egm_sim.pb.h"

int main(int argc, char** argv) {
  std::string proto = "rsi", type = "ImFree";
  int port = 0, idle_ms = 2000;
  double x = 0, y = 0, z = 0;
  long skip_from = -1, skip_count = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string n = argv[i], v = argv[i + 1];
    if (n == "--proto") proto = v;
    else if (n == "--port") port = std::atoi(v.c_str());
    else if (n == "--x") x = std::atof(v.c_str());
    else if (n == "--y") y = std::atof(v.c_str());
    else if (n == "--z") z = std::atof(v.c_str());
    else if (n == "--type") type = v;
    else if (n == "--skip-from") skip_from = std::atol(v.c_str());
    else if (n == "--skip-count") skip_count = std::atol(v.c_str());
    else if (n == "--idle-exit-ms") idle_ms = std::atoi(v.c_str());
    else { std::fprintf(stderr, "unknown option %s\n", n.c_str()); return 2; }
  }
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) { std::perror("bind"); return 2; }
  socklen_t al = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &al);
  std::printf("%u\n", ntohs(a.sin_port));
  std::fflush(stdout);

  long received = 0, valid = 0, invalid = 0, answered = 0, max_delay = -1, ipoc_steps_bad = 0, sources = 0;
  unsigned long long last_ipoc = 0;
  bool have_ipoc = false, started = false;
  sockaddr_in last_src{};
  static char buf[70 * 1024];
  while (true) {
    pollfd pf{fd, POLLIN, 0};
    const int r = poll(&pf, 1, started ? idle_ms : 60000);
    if (r <= 0) break;
    sockaddr_in src{};
    socklen_t sl = sizeof src;
    const ssize_t len = recvfrom(fd, buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&src), &sl);
    if (len < 0) continue;
    started = true;
    ++received;
    if (src.sin_port != last_src.sin_port || src.sin_addr.s_addr != last_src.sin_addr.s_addr) ++sources;
    last_src = src;
    std::string reply;
    if (proto == "rsi") {
      pugi::xml_document doc;
      if (!doc.load_buffer(buf, static_cast<size_t>(len)) || std::strcmp(doc.document_element().name(), "Rob") != 0 ||
          !doc.document_element().child("IPOC") || len > 8192) {
        ++invalid;
        continue;
      }
      const auto root = doc.document_element();
      const unsigned long long ipoc = std::strtoull(root.child("IPOC").text().get(), nullptr, 10);
      const long d = root.child("Delay").attribute("D").as_int(-1);
      if (d > max_delay) max_delay = d;
      if (have_ipoc && ipoc <= last_ipoc) ++ipoc_steps_bad;
      have_ipoc = true;
      last_ipoc = ipoc;
      char b[512];
      std::snprintf(b, sizeof b,
                    "<Sen Type=\"%s\"><RKorr X=\"%.4f\" Y=\"%.4f\" Z=\"%.4f\" A=\"0.0\" B=\"0.0\" C=\"0.0\"/>"
                    "<IPOC>%llu</IPOC></Sen>",
                    type.c_str(), x, y, z, ipoc);
      reply = b;
    } else {
      robot_sim::egm::EgmRobot m;
      if (len == 0 || !m.ParseFromArray(buf, static_cast<int>(len)) || !m.has_header() ||
          m.header().mtype() != robot_sim::egm::EgmHeader::MSGTYPE_DATA || !m.has_feedback()) {
        ++invalid;
        continue;
      }
      robot_sim::egm::EgmSensorPathCorr c;
      c.mutable_header()->set_seqno(static_cast<uint32_t>(answered));
      c.mutable_header()->set_tm(m.header().tm());
      c.mutable_header()->set_mtype(robot_sim::egm::EgmHeader::MSGTYPE_PATH_CORRECTION);
      c.mutable_pathcorr()->mutable_pos()->set_x(x);
      c.mutable_pathcorr()->mutable_pos()->set_y(y);
      c.mutable_pathcorr()->mutable_pos()->set_z(z);
      c.mutable_pathcorr()->set_age(5);
      reply = c.SerializeAsString();
    }
    const long index = valid++;
    if (skip_from >= 0 && index >= skip_from && index < skip_from + skip_count) continue;
    sendto(fd, reply.data(), reply.size(), 0, reinterpret_cast<sockaddr*>(&src), sl);
    ++answered;
  }
  std::printf("{\"received\": %ld, \"valid\": %ld, \"invalid\": %ld, \"answered\": %ld, \"max_delay\": %ld, "
              "\"ipoc_not_increasing\": %ld, \"source_changes\": %ld}\n",
              received, valid, invalid, answered, max_delay, ipoc_steps_bad, sources);
  close(fd);
  return 0;
}
