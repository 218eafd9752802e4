// Measured spectra in CSV: one sample per line, `wavelength, value`
// (wavelength in nm; a comma, semicolon, tab or spaces between the two).
// Blank lines and lines starting with '#' are skipped; a first line that is
// not two numbers is a header and skipped too. Wavelengths must increase
// strictly and lie in [200, 2000] nm, values be finite and >= 0, with at
// least two samples and some of them inside 360-830 nm. Between samples
// the spectrum is linear; outside them it is 0.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace caustica {

struct MeasuredSpectrum {
    std::vector<double> lambda, value;
    double operator()(double lambda_nm) const;
};

// Parses `text`; errors (InputError) name `file` and the line.
MeasuredSpectrum parse_spectrum_csv(std::string_view text, const std::string& file);
// Reads and parses the file (a regular file of at most 16 MiB).
MeasuredSpectrum load_spectrum_csv(const std::string& path);

}  // namespace caustica
