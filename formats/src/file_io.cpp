#include "probeforge/formats/file_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "probeforge/formats/container.h"

namespace probeforge::formats {
namespace {

Status io_fail(const std::filesystem::path& path, const char* what) {
  return Status::fail(ErrorCode::io_error, path.string() + ": " + what + ": " + std::strerror(errno));
}

// Closes a descriptor on every path out of a function.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

Status read_file(const std::filesystem::path& path, std::vector<std::byte>& out) {
  out.clear();
  Fd f{::open(path.c_str(), O_RDONLY | O_CLOEXEC)};
  if (f.fd < 0) return io_fail(path, "cannot open");
  struct stat st {};
  if (::fstat(f.fd, &st) != 0) return io_fail(path, "cannot stat");
  if (!S_ISREG(st.st_mode))
    return Status::fail(ErrorCode::io_error, path.string() + ": not a regular file");
  if (std::uint64_t(st.st_size) > kMaxFileSize)
    return Status::fail(ErrorCode::io_error, path.string() + ": larger than 1 TiB");
  out.resize(std::size_t(st.st_size));
  std::size_t done = 0;
  while (done < out.size()) {
    const ssize_t n = ::read(f.fd, out.data() + done, out.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return io_fail(path, "read failed");
    if (n == 0) break;  // the file shrank while we read it
    done += std::size_t(n);
  }
  out.resize(done);
  return Status::success();
}

std::filesystem::path temporary_path_for(const std::filesystem::path& path) {
  // The pid keeps two processes writing the same folder from sharing a temporary file. (Built
  // by appending: GCC 12 warns falsely on "." + std::string.)
  std::string name(".");
  name += path.filename().string();
  name += ".tmp.";
  name += std::to_string(::getpid());
  std::filesystem::path folder = path.parent_path();
  if (folder.empty()) folder = ".";
  return folder / name;
}

Status write_file_atomic(const std::filesystem::path& path, std::span<const std::byte> bytes) {
  std::filesystem::path folder = path.parent_path();
  if (folder.empty()) folder = ".";
  const std::filesystem::path temp = temporary_path_for(path);
  Fd f{::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644)};
  if (f.fd < 0) return io_fail(temp, "cannot create");
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(f.fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      Status s = io_fail(temp, "write failed");
      ::unlink(temp.c_str());
      return s;
    }
    done += std::size_t(n);
  }
  if (::fsync(f.fd) != 0) {
    Status s = io_fail(temp, "fsync failed");
    ::unlink(temp.c_str());
    return s;
  }
  ::close(f.fd);
  f.fd = -1;
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    Status s = io_fail(path, "rename failed");
    ::unlink(temp.c_str());
    return s;
  }
  Fd dir{::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC)};
  if (dir.fd >= 0) ::fsync(dir.fd);  // best effort: the rename itself already happened
  return Status::success();
}

Status write_text_atomic(const std::filesystem::path& path, std::string_view text) {
  return write_file_atomic(path, std::span<const std::byte>(reinterpret_cast<const std::byte*>(text.data()), text.size()));
}

}  // namespace probeforge::formats
