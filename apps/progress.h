// Progress on stderr: a bar with ETA on a terminal, plain lines otherwise.
#pragma once

#include <string>

namespace caustica {

class ProgressReporter {
public:
    ProgressReporter(std::string label, bool quiet);
    // fraction in [0, 1]; `detail` e.g. "pass 12/64".
    void update(double fraction, double elapsed_seconds, const std::string& detail);
    void finish(double elapsed_seconds, const std::string& detail);

private:
    std::string label_;
    bool quiet_;
    bool tty_;
    int last_decile_ = -1;
};

}  // namespace caustica
