// Errors and checks. InputError is bad user input (configuration, scene,
// files): the command line reports it as "file:line: key: message" and exits
// with status 2. CHECK guards invariants in every build, DCHECK in debug only.
#pragma once

#include <stdexcept>
#include <string>

namespace caustica {

class InputError : public std::runtime_error {
public:
    InputError(std::string file, int line, std::string key, const std::string& message)
        : std::runtime_error(format(file, line, key, message)),
          file_(std::move(file)),
          line_(line),
          key_(std::move(key)),
          message_(message) {}

    const std::string& file() const { return file_; }
    int line() const { return line_; }  // 0 when unknown
    const std::string& key() const { return key_; }
    const std::string& message() const { return message_; }  // without file, line and key

    static std::string format(const std::string& file, int line, const std::string& key,
                              const std::string& message);

private:
    std::string file_;
    int line_;
    std::string key_;
    std::string message_;
};

[[noreturn]] void check_failed(const char* expr, const char* file, int line);

}  // namespace caustica

#define CHECK(cond) \
    ((cond) ? static_cast<void>(0) : ::caustica::check_failed(#cond, __FILE__, __LINE__))
#ifdef CAUSTICA_DEBUG
#define DCHECK(cond) CHECK(cond)
#else
#define DCHECK(cond) static_cast<void>(0)
#endif
