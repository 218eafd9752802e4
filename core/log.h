// Log lines on stderr. --quiet lowers the level to warnings.
#pragma once

#include <string>

namespace caustica {

enum class LogLevel { Warning = 0, Info = 1 };

void set_log_level(LogLevel level);
LogLevel log_level();
void log_info(const std::string& message);
void log_warning(const std::string& message);

}  // namespace caustica
