#include "mapping/kernels.h"

namespace caustica {

bool parse_kernel(const std::string& name, KernelType* out) {
    if (name == "uniform") *out = KernelType::Uniform;
    else if (name == "cone") *out = KernelType::Cone;
    else if (name == "epanechnikov") *out = KernelType::Epanechnikov;
    else if (name == "biweight") *out = KernelType::Biweight;
    else return false;
    return true;
}

const char* kernel_name(KernelType k) {
    switch (k) {
        case KernelType::Uniform: return "uniform";
        case KernelType::Cone: return "cone";
        case KernelType::Epanechnikov: return "epanechnikov";
        case KernelType::Biweight: return "biweight";
    }
    return "?";
}

std::vector<std::string> kernel_names() {
    return {kernel_name(KernelType::Uniform), kernel_name(KernelType::Cone),
            kernel_name(KernelType::Epanechnikov), kernel_name(KernelType::Biweight)};
}

}  // namespace caustica
