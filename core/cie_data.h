// The CIE tables, generated at configure time from Debian's colord-data
// (cmake/cie_tables.cmake): read them through core/spectrum.h.
#pragma once

namespace caustica::cie_data {

// Values at start, start + step, ... (nm), `count` of them.
struct SampledData {
    double start, step;
    int count;
    const double* values;
};
struct NamedData {
    const char* name;
    SampledData data;
};

// The CIE 1931 2-degree colour-matching functions x, y, z (5 nm, 360-830 nm).
extern const SampledData kCmf[3];
// The CIE illuminants A, B, C, D50, D55, D65, D93, E, F1-F12 as colord
// ships them (relative spectral power).
extern const NamedData kIlluminants[];
extern const int kIlluminantCount;

}  // namespace caustica::cie_data
