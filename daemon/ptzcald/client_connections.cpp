#include "daemon/ptzcald/client_connections.h"

#include <sys/socket.h>

#include <cerrno>
#include <cstring>

#include "daemon/core/log.h"
#include "daemon/ptzcald/metrics.h"

namespace ptzcal::daemon {
namespace {

PTZCAL_LOG_CATEGORY(kLog, "Server");

}  // namespace

ClientConnections::ClientConnections(ConnectionLimits limits, std::string greeting, LineHandler on_line)
    : limits_(limits), greeting_(std::move(greeting)), on_line_(std::move(on_line)) {}

void ClientConnections::Accept(int listen_fd) {
  for (;;) {
    drivers::UniqueFd fd(accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC));
    if (!fd) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return;
      PTZCAL_LOG(kLog, kWarning) << "accept: "
                                 << (errno == EMFILE || errno == ENFILE ? "out of file descriptors" : std::strerror(errno));
      return;
    }
    Adopt(std::move(fd));
  }
}

int ClientConnections::Adopt(drivers::UniqueFd fd) {
  if (static_cast<int>(clients_.size()) >= limits_.max_clients) {
    DaemonMetricsRegistry().CountProtocolError(WireName(Errc::kBusy));
    const std::string line = EncodeError(nullptr, Errc::kBusy, "too many clients");
    (void)!send(fd.get(), line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    return 0;  // fd closes here
  }
  auto c = std::make_unique<Client>(limits_.max_line_bytes);
  c->id = next_id_++;
  c->fd = std::move(fd);
  c->out = greeting_;
  fd_to_client_[c->fd.get()] = c->id;
  PTZCAL_LOG(kLog, kDebug) << "client " << c->id << " connected";
  const int id = c->id;
  clients_[id] = std::move(c);
  return id;
}

void ClientConnections::AppendPollFds(std::vector<pollfd>* fds) const {
  for (const auto& [id, c] : clients_) {
    short ev = c->read_closed ? 0 : POLLIN;
    if (!c->out.empty()) ev |= POLLOUT;
    fds->push_back({c->fd.get(), ev, 0});
  }
}

void ClientConnections::OnPollEvents(int fd, short revents) {
  auto it = fd_to_client_.find(fd);
  if (it == fd_to_client_.end()) return;
  const int id = it->second;
  Client& c = *clients_.at(id);
  if (revents & (POLLERR | POLLNVAL)) {
    Close(id);
    return;
  }
  // POLLHUP after the end of input: the peer closed both directions, so nothing owed can be
  // delivered any more (and poll() would report it again at once).
  if ((revents & POLLHUP) && c.read_closed) {
    Close(id);
    return;
  }
  if (revents & (POLLIN | POLLHUP)) Read(c);
  if (!clients_.count(id)) return;
  if (revents & POLLOUT) Flush(c);
  CloseIfDone(id);
}

void ClientConnections::Read(Client& c) {
  char buf[16384];
  const int id = c.id;
  for (;;) {
    const ssize_t n = recv(c.fd.get(), buf, sizeof buf, 0);
    if (n > 0) {
      c.in.Append(buf, static_cast<size_t>(n));
      std::string line;
      for (;;) {
        const auto st = c.in.Next(&line);
        if (st == LineSplitter::Status::kNone) break;
        if (st == LineSplitter::Status::kOversize) {
          DaemonMetricsRegistry().CountProtocolError(WireName(Errc::kLineTooLong));
          Queue(c, EncodeError(nullptr, Errc::kLineTooLong,
                               "request line longer than " + std::to_string(limits_.max_line_bytes) +
                                   " bytes; discarded"));
        } else if (!line.empty()) {
          ++c.owed;
          on_line_(id, line);
        }
        if (!clients_.count(id)) return;
      }
      if (n < static_cast<ssize_t>(sizeof buf)) return;
      continue;
    }
    if (n == 0) {
      // Half-closed: the requests already read are still answered (CloseIfDone).
      c.read_closed = true;
      return;
    }
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return;
    Close(id);
    return;
  }
}

void ClientConnections::Flush(Client& c) {
  while (!c.out.empty()) {
    const ssize_t n = send(c.fd.get(), c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      c.out.erase(0, static_cast<size_t>(n));
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return;
    Close(c.id);
    return;
  }
}

void ClientConnections::Queue(Client& c, const std::string& line) {
  if (c.out.size() + line.size() > limits_.max_output_bytes) {
    PTZCAL_LOG(kLog, kWarning) << "client " << c.id << " does not read its replies; dropped";
    Close(c.id);
    return;
  }
  const bool was_empty = c.out.empty();
  c.out += line;
  if (was_empty) Flush(c);
}

void ClientConnections::Reply(int client, const std::string& line) {
  auto it = clients_.find(client);
  if (it == clients_.end()) return;
  Client& c = *it->second;
  if (c.owed > 0) --c.owed;
  Queue(c, line);
  CloseIfDone(client);
}

void ClientConnections::Event(int client, const std::string& line) {
  auto it = clients_.find(client);
  if (it != clients_.end()) Queue(*it->second, line);
}

void ClientConnections::Broadcast(std::string_view topic, const std::string& line, int except_client) {
  std::vector<int> ids;
  for (const auto& [id, c] : clients_)
    if (id != except_client && c->subscriptions.count(topic)) ids.push_back(id);
  for (int id : ids) Event(id, line);
}

void ClientConnections::SetSubscriptions(int client, std::set<std::string> topics) {
  auto it = clients_.find(client);
  if (it == clients_.end()) return;
  it->second->subscriptions.clear();
  it->second->subscriptions.insert(topics.begin(), topics.end());
}

bool ClientConnections::AnySubscriber(std::string_view topic) const {
  for (const auto& [id, c] : clients_)
    if (c->subscriptions.count(topic)) return true;
  return false;
}

size_t ClientConnections::owed(int client) const {
  auto it = clients_.find(client);
  return it == clients_.end() ? 0 : it->second->owed;
}

void ClientConnections::CloseIfDone(int id) {
  auto it = clients_.find(id);
  if (it == clients_.end()) return;
  const Client& c = *it->second;
  if (c.read_closed && c.owed == 0 && c.out.empty()) Close(id);
}

void ClientConnections::Close(int id) {
  auto it = clients_.find(id);
  if (it == clients_.end()) return;
  PTZCAL_LOG(kLog, kDebug) << "client " << id << " closed";
  fd_to_client_.erase(it->second->fd.get());
  clients_.erase(it);
  if (on_close_) on_close_(id);
}

void ClientConnections::FlushAndCloseAll() {
  std::vector<int> ids;
  for (const auto& [id, c] : clients_) ids.push_back(id);
  for (int id : ids)
    if (auto it = clients_.find(id); it != clients_.end()) Flush(*it->second);
  clients_.clear();
  fd_to_client_.clear();
}

}  // namespace ptzcal::daemon
