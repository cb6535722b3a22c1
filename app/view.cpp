// `lightbake view`: a small static HTTP/1.1 server on 127.0.0.1 (POSIX sockets, one thread, a
// poll loop): each connection sends one GET or HEAD, gets one answer and is closed. Browsers
// open connections they send nothing on (pre-connects); the loop serves the others meanwhile
// and drops such a connection after a few seconds.
#include "view.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include <lightbake/lightbake.h>

#include "cli_util.h"
#include "exit_codes.h"

extern char** environ;

namespace lightbake::cli {
namespace fs = std::filesystem;
namespace {

constexpr std::size_t kMaxRequestBytes = 16 * 1024;
constexpr auto kIdleTimeout = std::chrono::seconds(10);

volatile std::sig_atomic_t stopSignal = 0;
void noteStop(int signal) {
  stopSignal = signal;
}

void installStopHandlers() {
  struct sigaction action {};
  action.sa_handler = noteStop;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;  // a second Ctrl-C ends the process at once
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  std::signal(SIGPIPE, SIG_IGN);  // a browser that closes early is an error return, not a signal
}

// A file descriptor closed when it goes out of scope.
class Fd {
 public:
  explicit Fd(int fd = -1) : fd_(fd) {}
  Fd(Fd&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  Fd& operator=(Fd&& other) noexcept {
    std::swap(fd_, other.fd_);
    return *this;
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }

 private:
  int fd_;
};

fs::path executablePath() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : self;
}

// The web root: the first candidate that holds the viewer, the plugin and three.js.
fs::path findWebRoot() {
  const std::vector<fs::path> candidates = view::webRootCandidates(executablePath());
  std::string looked;
  for (const fs::path& root : candidates) {
    std::error_code ec;
    const bool complete =
        fs::is_regular_file(root / "viewer" / "index.html", ec) &&
        fs::is_regular_file(root / "lightbake-three" / "index.js", ec) &&
        fs::is_regular_file(root / "node_modules/three/build/three.module.js", ec);
    if (complete) return fs::weakly_canonical(root, ec);
    looked += "\n  " + root.string();
  }
  throw Error(
      "view: the viewer's web files (viewer/, lightbake-three/ and node_modules/three, which the "
      "build installs with npm ci from web/package-lock.json) are in none of:" +
      looked +
      "\nbuild the `web` target with npm available (cmake --build BUILD --target web), or set "
      "LIGHTBAKE_WEB_DIR");
}

std::string readWholeFile(const fs::path& path, bool& ok) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  ok = static_cast<bool>(in) || in.eof();
  return text.str();
}

Fd listenOn(int port) {
  Fd fd(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
  if (fd.get() < 0) throw Error(fmt::format("view: socket: {}", std::strerror(errno)));
  const int yes = 1;
  // Lets a restarted viewer take its port back at once from connections in TIME_WAIT; a port
  // another process listens on stays refused.
  ::setsockopt(fd.get(), SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd.get(), reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) {
    const int error = errno;
    if (error == EADDRINUSE)
      throw Error(fmt::format(
          "view: port {} on 127.0.0.1 is in use (another viewer or server?); choose another with "
          "--port N, or --port 0 for any free port",
          port));
    throw Error(
        fmt::format("view: cannot listen on 127.0.0.1 port {}: {}", port, std::strerror(error)));
  }
  if (::listen(fd.get(), 64) != 0)
    throw Error(fmt::format("view: listen on port {}: {}", port, std::strerror(errno)));
  ::fcntl(fd.get(), F_SETFL, ::fcntl(fd.get(), F_GETFL) | O_NONBLOCK);
  return fd;
}

int boundPort(const Fd& fd) {
  sockaddr_in address{};
  socklen_t length = sizeof address;
  ::getsockname(fd.get(), reinterpret_cast<sockaddr*>(&address), &length);
  return ntohs(address.sin_port);
}

// Sends all of `bytes` (the socket is blocking with a send timeout); false when the peer went.
bool sendAll(int fd, const char* bytes, std::size_t size) {
  while (size > 0) {
    const ssize_t sent = ::send(fd, bytes, size, MSG_NOSIGNAL);
    if (sent < 0 && errno == EINTR) continue;
    if (sent <= 0) return false;
    bytes += sent;
    size -= static_cast<std::size_t>(sent);
  }
  return true;
}

struct Response {
  int status = 200;
  std::string contentType = "text/plain; charset=utf-8";
  std::string body;
};

const char* reasonOf(int status) {
  switch (status) {
    case 200:
      return "OK";
    case 400:
      return "Bad Request";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 500:
      return "Internal Server Error";
  }
  return "Error";
}

void respond(int fd, const Response& r, bool head) {
  const std::string header = fmt::format(
      "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-store\r\n"
      "X-Content-Type-Options: nosniff\r\nConnection: close\r\n{}\r\n",
      r.status, reasonOf(r.status), r.contentType, r.body.size(),
      r.status == 405 ? "Allow: GET, HEAD\r\n" : "");
  timeval timeout{10, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &timeout, sizeof timeout);
  if (sendAll(fd, header.data(), header.size()) && !head) sendAll(fd, r.body.data(), r.body.size());
}

struct Site {
  fs::path webRoot, glb;
  std::string info;  // /info.json
};

Response answer(const Site& site, const std::string& method, const std::string& target) {
  if (method != "GET" && method != "HEAD") return {405, "text/plain; charset=utf-8", "GET only\n"};
  const std::string path = target.substr(0, target.find_first_of("?#"));
  bool ok = true;
  if (path == "/scene.glb") {
    Response r{200, "model/gltf-binary", readWholeFile(site.glb, ok)};
    if (!ok) return {500, "text/plain; charset=utf-8", "cannot read the .glb\n"};
    return r;
  }
  if (path == "/info.json") return {200, "application/json", site.info};
  const fs::path file = view::staticFileFor(site.webRoot, path);
  std::error_code ec;
  if (file.empty() || !fs::is_regular_file(file, ec))
    return {404, "text/plain; charset=utf-8", "not found\n"};
  // Inside the web root even through a symbolic link.
  const fs::path real = fs::canonical(file, ec);
  const std::string root = site.webRoot.string() + "/";
  if (ec || real.string().compare(0, root.size(), root) != 0)
    return {404, "text/plain; charset=utf-8", "not found\n"};
  Response r{200, view::contentTypeOf(real), readWholeFile(real, ok)};
  if (!ok) return {500, "text/plain; charset=utf-8", "cannot read the file\n"};
  return r;
}

struct Connection {
  Fd fd;
  std::string request;
  std::chrono::steady_clock::time_point since;
};

// Reads what `c` has sent; once its request line and headers are in, answers and returns true
// (the connection is done). Returns true as well for a peer that closed or sent too much.
bool serviceConnection(const Site& site, Connection& c) {
  char buffer[4096];
  const ssize_t got = ::recv(c.fd.get(), buffer, sizeof buffer, MSG_DONTWAIT);
  if (got < 0) return errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR;
  if (got == 0) return true;
  c.request.append(buffer, static_cast<std::size_t>(got));
  if (c.request.find("\r\n\r\n") == std::string::npos) {
    if (c.request.size() <= kMaxRequestBytes) return false;
    respond(c.fd.get(), {400, "text/plain; charset=utf-8", "request too large\n"}, false);
    return true;
  }
  std::istringstream line(c.request.substr(0, c.request.find("\r\n")));
  std::string method, target, version;
  line >> method >> target >> version;
  if (target.empty() || target[0] != '/' || version.rfind("HTTP/1.", 0) != 0) {
    respond(c.fd.get(), {400, "text/plain; charset=utf-8", "bad request\n"}, false);
    return true;
  }
  // Blocking for the answer (SO_SNDTIMEO bounds it).
  ::fcntl(c.fd.get(), F_SETFL, ::fcntl(c.fd.get(), F_GETFL) & ~O_NONBLOCK);
  respond(c.fd.get(), answer(site, method, target), method == "HEAD");
  return true;
}

// Serves until a stop signal.
void serve(const Site& site, const Fd& listener, pid_t& opener) {
  std::vector<Connection> connections;
  while (stopSignal == 0) {
    std::vector<pollfd> fds{{listener.get(), POLLIN, 0}};
    for (const Connection& c : connections) fds.push_back({c.fd.get(), POLLIN, 0});
    const int ready = ::poll(fds.data(), fds.size(), 250);
    if (opener > 0 && ::waitpid(opener, nullptr, WNOHANG) == opener) opener = 0;
    if (ready < 0) {
      if (errno == EINTR) continue;
      throw Error(fmt::format("view: poll: {}", std::strerror(errno)));
    }
    const auto now = std::chrono::steady_clock::now();
    std::vector<Connection> open;
    for (std::size_t i = 0; i < connections.size(); ++i) {
      const bool done = (fds[i + 1].revents & (POLLIN | POLLHUP | POLLERR)) != 0 &&
                        serviceConnection(site, connections[i]);
      if (!done && now - connections[i].since < kIdleTimeout)
        open.push_back(std::move(connections[i]));
    }
    connections = std::move(open);
    if (fds[0].revents & POLLIN)
      for (;;) {
        const int client =
            ::accept4(listener.get(), nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
        if (client < 0) break;
        connections.push_back({Fd(client), {}, now});
      }
  }
}

// xdg-open URL, its output silenced, in a session of its own: the Ctrl-C that stops the viewer
// must not reach a browser that xdg-open started. 0 when it could not be started.
pid_t openBrowser(const std::string& url) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
#ifdef POSIX_SPAWN_SETSID
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSID);
#else
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETPGROUP);
#endif
  pid_t pid = 0;
  std::string program = "xdg-open", argument = url;
  char* argv[] = {program.data(), argument.data(), nullptr};
  const int error = ::posix_spawnp(&pid, "xdg-open", &actions, &attributes, argv, environ);
  posix_spawnattr_destroy(&attributes);
  posix_spawn_file_actions_destroy(&actions);
  return error == 0 ? pid : 0;
}

std::string jsonString(const std::string& text) {
  std::string out = "\"";
  for (unsigned char c : text) {
    if (c == '"' || c == '\\')
      out += {'\\', static_cast<char>(c)};
    else if (c < 0x20)
      out += fmt::format("\\u{:04x}", c);
    else
      out += static_cast<char>(c);
  }
  return out + "\"";
}

// What the terminal is told about the file: how much of it has light maps, and why it will look
// unlit when none does.
void describe(const Scene& scene, const std::string& file) {
  std::size_t lit = 0;
  for (const Material& m : scene.materials) lit += m.lightmapTexture.image >= 0 ? 1 : 0;
  if (lit == 0)
    std::fprintf(stderr,
                 "%s: warning: no light maps (MOZ_lightmap) in the file: nothing baked to show, "
                 "so it looks unlit (the page shows its base colours); bake it first: lightbake "
                 "bake %s -o FOLDER\n",
                 file.c_str(), file.c_str());
  else
    std::fprintf(stderr, "view: %s: %zu of %zu materials light-mapped, %zu cameras, %zu lights\n",
                 file.c_str(), lit, scene.materials.size(), scene.cameras.size(),
                 scene.lights.size());
}

}  // namespace

namespace view {

std::vector<fs::path> webRootCandidates(const fs::path& executable) {
  std::vector<fs::path> out;
  if (const char* env = std::getenv("LIGHTBAKE_WEB_DIR"); env && *env) out.emplace_back(env);
  if (!executable.empty()) {
    const fs::path dir = executable.parent_path();
    out.push_back(dir / "web");
    out.push_back(dir.parent_path() / "share" / "lightbake" / "web");
  }
  return out;
}

fs::path staticFileFor(const fs::path& webRoot, const std::string& target) {
  std::string path;
  for (std::size_t i = 0; i < target.size(); ++i) {
    if (target[i] == '%') {
      if (i + 2 >= target.size() || !std::isxdigit(static_cast<unsigned char>(target[i + 1])) ||
          !std::isxdigit(static_cast<unsigned char>(target[i + 2])))
        return {};
      path += static_cast<char>(std::stoi(target.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      path += target[i];
    }
  }
  if (path.empty() || path[0] != '/' || path.find('\0') != std::string::npos ||
      path.find('\\') != std::string::npos)
    return {};
  if (path == "/") return webRoot / "viewer" / "index.html";
  std::vector<std::string> segments;
  for (std::size_t start = 1;;) {
    const std::size_t end = path.find('/', start);
    const std::string segment = path.substr(start, end - start);
    if (segment.empty() || segment == "." || segment == "..") return {};
    segments.push_back(segment);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  if (segments.size() < 2) return {};
  fs::path file;
  std::size_t first = 1;
  if (segments[0] == "viewer" || segments[0] == "lightbake-three") {
    file = webRoot / segments[0];
  } else if (segments[0] == "three" && segments[1] == "build") {
    file = webRoot / "node_modules" / "three" / "build";
    first = 2;
  } else if (segments[0] == "three" && segments.size() > 3 && segments[1] == "examples" &&
             segments[2] == "jsm") {
    file = webRoot / "node_modules" / "three" / "examples" / "jsm";
    first = 3;
  } else {
    return {};
  }
  if (first >= segments.size()) return {};
  for (std::size_t i = first; i < segments.size(); ++i) file /= segments[i];
  return file;
}

const char* contentTypeOf(const fs::path& file) {
  static const std::map<std::string, const char*> types{{".html", "text/html; charset=utf-8"},
                                                        {".js", "text/javascript; charset=utf-8"},
                                                        {".mjs", "text/javascript; charset=utf-8"},
                                                        {".css", "text/css; charset=utf-8"},
                                                        {".json", "application/json"},
                                                        {".png", "image/png"},
                                                        {".svg", "image/svg+xml"},
                                                        {".wasm", "application/wasm"},
                                                        {".md", "text/markdown; charset=utf-8"}};
  const auto it = types.find(lowerExtension(file.string()));
  return it == types.end() ? "application/octet-stream" : it->second;
}

}  // namespace view

int runView(const ViewArgs& a) {
  if (lowerExtension(a.input) != ".glb")
    throw Error(fmt::format(
        "{}: view shows one self-contained .glb; write one with lightbake bake, or lightbake "
        "convert {} -o FILE.glb",
        a.input, a.input));
  Site site;
  site.glb = fs::absolute(a.input);
  const Scene scene = loadScene(site.glb);  // a clear error for a file that is not a glTF
  for (const std::string& w : scene.warnings)
    std::fprintf(stderr, "%s: warning: %s\n", a.input.c_str(), flagNames(w).c_str());
  describe(scene, a.input);
  site.webRoot = findWebRoot();
  site.info = fmt::format("{{\"file\": {}, \"lightbake\": \"0.1.0\"}}\n",
                          jsonString(site.glb.filename().string()));
  installStopHandlers();
  const Fd listener = listenOn(a.port);
  const std::string url = fmt::format("http://127.0.0.1:{}/", boundPort(listener));
  std::printf("lightbake view: %s at %s (Ctrl-C stops)\n", a.input.c_str(), url.c_str());
  std::fflush(stdout);
  pid_t opener = 0;
  if (a.open) {
    opener = openBrowser(url);
    if (opener == 0)
      std::fprintf(stderr, "view: could not run xdg-open; open %s in a browser\n", url.c_str());
  }
  serve(site, listener, opener);
  std::fprintf(stderr, "lightbake view: stopped (%s)\n", signalName(stopSignal).c_str());
  return kSuccess;
}

}  // namespace lightbake::cli
