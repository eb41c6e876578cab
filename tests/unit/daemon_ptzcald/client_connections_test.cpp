// The connection and framing layer on socket pairs: greeting, one handler call per line, replies
// owed across a half-close, oversize lines, slow readers, peers that vanish.
#include "daemon/ptzcald/client_connections.h"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <string>
#include <vector>

namespace ptzcal::daemon {
namespace {

class ConnectionsTest : public ::testing::Test {
 protected:
  ConnectionsTest()
      : conns_(limits(), "HELLO\n", [this](int client, const std::string& line) { lines_.push_back({client, line}); }) {}

  static ConnectionLimits limits() {
    ConnectionLimits l;
    l.max_line_bytes = 64;
    l.max_clients = 2;
    l.max_output_bytes = 1024;
    return l;
  }

  // A connected pair: the server end goes to the layer, the other end is the test's client.
  int Connect(int* client_id) {
    int sv[2];
    EXPECT_EQ(socketpair(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0, sv), 0);
    *client_id = conns_.Adopt(drivers::UniqueFd(sv[0]));
    peers_.emplace_back(sv[1]);
    Pump();  // the greeting goes out when the socket is writable
    return sv[1];
  }

  // One poll round over the layer's descriptors.
  void Pump() {
    std::vector<pollfd> fds;
    conns_.AppendPollFds(&fds);
    if (fds.empty()) return;
    ASSERT_GE(poll(fds.data(), fds.size(), 100), 0);
    for (const pollfd& p : fds)
      if (p.revents) conns_.OnPollEvents(p.fd, p.revents);
  }

  static std::string ReadAll(int fd) {
    std::string s;
    char buf[4096];
    for (;;) {
      const ssize_t n = recv(fd, buf, sizeof buf, MSG_DONTWAIT);
      if (n <= 0) return s;
      s.append(buf, static_cast<size_t>(n));
    }
  }
  static bool PeerSeesEof(int fd) {
    char c;
    return recv(fd, &c, 1, MSG_DONTWAIT) == 0;
  }
  static void Write(int fd, const std::string& s) { ASSERT_EQ(send(fd, s.data(), s.size(), 0), static_cast<ssize_t>(s.size())); }

  struct Got {
    int client;
    std::string line;
  };
  std::vector<Got> lines_;
  ClientConnections conns_;
  std::vector<drivers::UniqueFd> peers_;
};

TEST_F(ConnectionsTest, GreetsThenHandsOverEachLineOnce) {
  int id = 0;
  const int peer = Connect(&id);
  ASSERT_GT(id, 0);
  EXPECT_EQ(ReadAll(peer), "HELLO\n");
  Write(peer, "{\"a\":1}\r\n\n{\"b\"");
  Pump();
  Write(peer, ":2}\n");
  Pump();
  ASSERT_EQ(lines_.size(), 2u);  // the empty line is no request
  EXPECT_EQ(lines_[0].line, "{\"a\":1}");
  EXPECT_EQ(lines_[1].line, "{\"b\":2}");
  EXPECT_EQ(lines_[1].client, id);
  EXPECT_EQ(conns_.owed(id), 2u);
  conns_.Reply(id, "R1\n");
  EXPECT_EQ(conns_.owed(id), 1u);
  EXPECT_EQ(ReadAll(peer), "R1\n");
}

TEST_F(ConnectionsTest, AHalfClosedClientGetsEveryOwedReplyBeforeTheClose) {
  int id = 0;
  const int peer = Connect(&id);
  ReadAll(peer);
  Write(peer, "one\ntwo\nthree\n");
  ASSERT_EQ(shutdown(peer, SHUT_WR), 0);
  Pump();
  Pump();
  ASSERT_EQ(lines_.size(), 3u);
  ASSERT_TRUE(conns_.Has(id)) << "closed while three replies were owed";
  conns_.Reply(id, "A\n");
  conns_.Event(id, "EVENT\n");  // events are no answers
  conns_.Reply(id, "B\n");
  Pump();
  EXPECT_TRUE(conns_.Has(id));
  conns_.Reply(id, "C\n");
  EXPECT_FALSE(conns_.Has(id)) << "nothing owed, output flushed: closes";
  EXPECT_EQ(ReadAll(peer), "A\nEVENT\nB\nC\n");
  EXPECT_TRUE(PeerSeesEof(peer));
}

TEST_F(ConnectionsTest, APeerThatClosedEntirelyIsDroppedEvenWithRepliesOwed) {
  int id = 0;
  Connect(&id);
  Write(peers_.back().get(), "one\n");
  peers_.back().reset();
  Pump();
  Pump();
  EXPECT_FALSE(conns_.Has(id));
}

TEST_F(ConnectionsTest, AnOversizeLineIsAnsweredOnceAndTheNextLineWorks) {
  int id = 0;
  const int peer = Connect(&id);
  ReadAll(peer);
  Write(peer, std::string(100, 'x'));
  Pump();
  Write(peer, std::string(100, 'y') + "\nok\n");
  Pump();
  const std::string got = ReadAll(peer);
  EXPECT_NE(got.find("\"line-too-long\""), std::string::npos) << got;
  EXPECT_EQ(got.find("line-too-long", got.find("line-too-long") + 1), std::string::npos) << "reported twice: " << got;
  ASSERT_EQ(lines_.size(), 1u);
  EXPECT_EQ(lines_[0].line, "ok");
}

TEST_F(ConnectionsTest, AClientThatReadsNothingIsDroppedPastTheOutputLimit) {
  int id = 0;
  Connect(&id);
  const std::string line(200, 'e');
  for (int i = 0; i < 10000 && conns_.Has(id); ++i) conns_.Event(id, line + "\n");
  EXPECT_FALSE(conns_.Has(id));
}

TEST_F(ConnectionsTest, ClientsOverTheLimitGetBusyAndSubscriptionsSelectBroadcasts) {
  int a = 0, b = 0, c = 0;
  const int pa = Connect(&a);
  const int pb = Connect(&b);
  const int pc = Connect(&c);
  EXPECT_EQ(c, 0);
  EXPECT_NE(ReadAll(pc).find("\"busy\""), std::string::npos);
  ReadAll(pa);
  ReadAll(pb);
  conns_.SetSubscriptions(a, {"drift"});
  EXPECT_TRUE(conns_.AnySubscriber("drift"));
  EXPECT_FALSE(conns_.AnySubscriber("position"));
  conns_.Broadcast("drift", "D\n");
  conns_.Broadcast("position", "P\n");
  EXPECT_EQ(ReadAll(pa), "D\n");
  EXPECT_EQ(ReadAll(pb), "");
}

}  // namespace
}  // namespace ptzcal::daemon
