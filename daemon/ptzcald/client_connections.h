// The connection and framing layer of ptzcald: the accepted clients of the Unix socket, each with
// its line splitter (daemon/core/protocol.h), its output buffer and its event subscriptions. It
// knows lines, replies and events, never what a command means: every complete request line goes
// to the line handler, and the handlers answer through Reply() and Event().
//
// A client that half-closes (shutdown(SHUT_WR)) is still owed the answer to every request it sent
// (docs/protocol.md, "Framing"): the layer counts the requests handed out and the replies given
// back, and closes the connection only when none is owed and the output is flushed.
#pragma once

#include <poll.h>

#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "daemon/core/protocol.h"
#include "drivers/common/unique_fd.h"

namespace ptzcal::daemon {

struct ConnectionLimits {
  size_t max_line_bytes = kDefaultMaxLineBytes;
  int max_clients = 64;
  size_t max_output_bytes = 4u << 20;  // a client that reads nothing is dropped past this
};

class ClientConnections {
 public:
  // Called once per request line (never empty, newline stripped); the handler owes exactly one
  // Reply() for it, now or later.
  using LineHandler = std::function<void(int client, const std::string& line)>;
  using CloseHandler = std::function<void(int client)>;

  ClientConnections(ConnectionLimits limits, std::string greeting, LineHandler on_line);
  ClientConnections(const ClientConnections&) = delete;
  ClientConnections& operator=(const ClientConnections&) = delete;

  void set_on_close(CloseHandler on_close) { on_close_ = std::move(on_close); }

  // Accepts every pending connection of a non-blocking listening socket.
  void Accept(int listen_fd);
  // Takes a connected socket (non-blocking) as a new client, greets it, returns its id (> 0), or
  // 0 when the client limit refused it (it gets one `busy` error and is closed).
  int Adopt(drivers::UniqueFd fd);

  // The descriptors to poll, and what poll() said about one of them.
  void AppendPollFds(std::vector<pollfd>* fds) const;
  void OnPollEvents(int fd, short revents);

  // The answer to one request of `client` (a REPLY or an ERROR line). Client 0 stands for the
  // daemon itself (a reload on SIGHUP): its replies go nowhere.
  void Reply(int client, const std::string& line);
  // An unsolicited line (an event) to one client, or to every subscriber of `topic`.
  void Event(int client, const std::string& line);
  void Broadcast(std::string_view topic, const std::string& line, int except_client = 0);

  void SetSubscriptions(int client, std::set<std::string> topics);
  bool AnySubscriber(std::string_view topic) const;

  size_t size() const { return clients_.size(); }
  bool Has(int client) const { return clients_.count(client) > 0; }
  size_t owed(int client) const;

  // At shutdown: writes what can be written without blocking, then closes everything.
  void FlushAndCloseAll();

 private:
  struct Client {
    int id = 0;
    drivers::UniqueFd fd;
    LineSplitter in;
    std::string out;
    bool read_closed = false;
    size_t owed = 0;  // requests handed to the handler and not yet answered
    std::set<std::string, std::less<>> subscriptions;
    explicit Client(size_t max_line) : in(max_line) {}
  };

  void Read(Client& c);
  void Flush(Client& c);
  void Queue(Client& c, const std::string& line);
  void CloseIfDone(int id);
  void Close(int id);

  ConnectionLimits limits_;
  std::string greeting_;
  LineHandler on_line_;
  CloseHandler on_close_;
  std::map<int, std::unique_ptr<Client>> clients_;
  std::map<int, int> fd_to_client_;
  int next_id_ = 1;
};

}  // namespace ptzcal::daemon
