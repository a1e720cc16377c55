// libFuzzer: the cube reader (sim/sim_records.h) on damaged cubes. Raw bytes would mostly
// exercise the HDF5 library's own decoder (not ours, and not ours to fix), so the input is a
// list of edits applied to a valid cube (PHOTONGATE_FUZZ_CUBE, made by scripts/fuzz.sh with
// `photongate simulate tests/fuzz/tiny_cube.json`): an element of any dataset or numeric
// attribute overwritten with arbitrary bytes (NaN, infinities, huge counts, wrong spans and
// offsets), a dataset or attribute deleted, or the file cut short. Then the cube is opened and
// every pulse, its background rates and its spans read, with the pulse table in memory and
// streamed.
#include <fuzzer/FuzzedDataProvider.h>
#include <hdf5.h>

#include <fstream>
#include <iterator>
#include <vector>

#include "sim/sim_records.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

const char* const kDatasets[] = {"/cube/span_col",
                                 "/cube/span_first_bin",
                                 "/cube/span_length",
                                 "/cube/span_offset",
                                 "/cube/span_pulse",
                                 "/cube/span_row",
                                 "/cube/values",
                                 "/focal_plane/los_rx",
                                 "/pulses/background_rate_hz",
                                 "/pulses/emission_time_s",
                                 "/pulses/gate_start_s",
                                 "/pulses/mount_angles_rad",
                                 "/pulses/platform_position_enu_m",
                                 "/pulses/platform_q_enu_from_body",
                                 "/pulses/receiver_position_enu_m",
                                 "/pulses/receiver_q_enu_from_rx",
                                 "/pulses/reported_platform_position_enu_m",
                                 "/pulses/reported_platform_q_enu_from_body",
                                 "/pulses/source_position_enu_m",
                                 "/pulses/source_q_enu_from_src",
                                 "/pulses/span_count",
                                 "/pulses/span_start",
                                 "/pulses/task",
                                 "/pulses/total_counts"};

std::vector<uint8_t> base_cube() {
    const char* p = std::getenv("PHOTONGATE_FUZZ_CUBE");
    if (!p) {
        std::fprintf(stderr, "fuzz_cube: set PHOTONGATE_FUZZ_CUBE to a cube (scripts/fuzz.sh)\n");
        std::abort();
    }
    std::ifstream in(p, std::ios::binary);
    std::vector<uint8_t> b((std::istreambuf_iterator<char>(in)), {});
    if (b.empty()) std::abort();
    return b;
}

// Overwrites element `index` (modulo the element count) of a dataset or attribute with bytes.
void poke(hid_t obj, bool attribute, uint64_t index, const std::vector<uint8_t>& bytes) {
    const hid_t space = attribute ? H5Aget_space(obj) : H5Dget_space(obj);
    const hid_t type = attribute ? H5Aget_type(obj) : H5Dget_type(obj);
    const hssize_t n = H5Sget_simple_extent_npoints(space);
    const size_t elem = H5Tget_size(type);
    if (n > 0 && n < (1 << 22) && H5Tget_class(type) != H5T_STRING && elem <= 16) {
        std::vector<uint8_t> buf(size_t(n) * elem);
        const herr_t rd = attribute ? H5Aread(obj, type, buf.data())
                                    : H5Dread(obj, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data());
        if (rd >= 0) {
            const size_t at = size_t(index % uint64_t(n)) * elem;
            for (size_t k = 0; k < elem && k < bytes.size(); ++k) buf[at + k] = bytes[k];
            if (attribute)
                H5Awrite(obj, type, buf.data());
            else
                H5Dwrite(obj, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data());
        }
    }
    H5Tclose(type), H5Sclose(space);
}

std::vector<std::string> root_attributes(hid_t file) {
    std::vector<std::string> names;
    H5Aiterate2(
        file, H5_INDEX_NAME, H5_ITER_INC, nullptr,
        [](hid_t, const char* name, const H5A_info_t*, void* out) -> herr_t {
            static_cast<std::vector<std::string>*>(out)->push_back(name);
            return 0;
        },
        &names);
    return names;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace photongate;
    fuzz::quiet();
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    static const std::vector<uint8_t> base = base_cube();
    const auto& path = fuzz::write_input(base.data(), base.size(), ".h5");
    FuzzedDataProvider in(data, size);
    size_t cut = 0;
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    if (f < 0) std::abort();  // the base cube must open
    const std::vector<std::string> attrs = root_attributes(f);
    for (int edits = 0; edits < 8 && in.remaining_bytes() > 0; ++edits) {
        const int op = in.ConsumeIntegralInRange(0, 4);
        const uint64_t index = in.ConsumeIntegral<uint16_t>();
        if (op <= 1) {  // a dataset element
            const char* name =
                kDatasets[in.ConsumeIntegralInRange<size_t>(0, std::size(kDatasets) - 1)];
            const std::vector<uint8_t> bytes = in.ConsumeBytes<uint8_t>(8);
            const hid_t ds = H5Dopen2(f, name, H5P_DEFAULT);
            if (ds >= 0) poke(ds, false, index, bytes), H5Dclose(ds);
        } else if (op == 2) {  // a root attribute element
            const std::string& name = attrs[in.ConsumeIntegralInRange<size_t>(0, attrs.size() - 1)];
            const std::vector<uint8_t> bytes = in.ConsumeBytes<uint8_t>(8);
            const hid_t a = H5Aopen(f, name.c_str(), H5P_DEFAULT);
            if (a >= 0) poke(a, true, index, bytes), H5Aclose(a);
        } else if (op == 3) {  // delete a dataset or an attribute
            if (in.ConsumeBool())
                H5Ldelete(f,
                          kDatasets[in.ConsumeIntegralInRange<size_t>(0, std::size(kDatasets) - 1)],
                          H5P_DEFAULT);
            else
                H5Adelete(f, attrs[in.ConsumeIntegralInRange<size_t>(0, attrs.size() - 1)].c_str());
        } else {  // cut the file short after closing it
            cut = 1 + in.ConsumeIntegralInRange<size_t>(0, base.size() - 1);
        }
    }
    H5Fclose(f);
    if (cut) std::filesystem::resize_file(path, cut);
    fuzz::expect_refusal_or_success([&] {
        const sim::CubeReader r(path);
        sim::PulseSpans spans;
        for (uint64_t p = 0; p < r.pulses().size(); ++p) {
            (void)r.background_rate_hz(p);
            r.read_pulse(p, spans);
        }
    });
    // The streamed table the detect stage reads, forwards and then backwards.
    fuzz::expect_refusal_or_success([&] {
        const sim::CubeReader r(path, sim::PulseTable::kStreamed);
        sim::PulseSpans spans;
        for (uint64_t p = 0; p < r.pulse_count(); ++p) {
            (void)r.record(p);
            (void)r.background_rate_hz(p);
            r.read_pulse(p, spans);
        }
        for (uint64_t p = r.pulse_count(); p-- > 0;) r.read_pulse(p, spans);
    });
    return 0;
}
