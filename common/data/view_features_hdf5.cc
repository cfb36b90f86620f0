// HDF5 feature files through the C API. The serial libhdf5 Debian ships is not thread-safe, so
// every call into it holds one process-wide lock; a read is a single H5Dread, so the lock is held
// for a memcpy-sized moment per viewpoint. libhdf5 is not hardened against damaged files, so the
// file's structure is first read in a watched child process, and a dataset's stored size must
// match its shape before any value is read.
#include "common/data/view_features_hdf5.h"

#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "common/data/view_features.h"

namespace atena {
namespace {

std::mutex& Hdf5Lock() {
  static std::mutex m;
  return m;
}

// libhdf5 prints an error stack to stderr on every failed call unless told not to; our errors are
// values with their own messages.
void QuietHdf5() {
  static std::once_flag once;
  std::call_once(once, [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    // A dataset names its compression filter by number, and libhdf5 would dlopen a plugin for an
    // unknown one from HDF5_PLUGIN_PATH: a file must not choose code to load.
    H5PLset_loading_state(0);
  });
}

// Closes an hid_t with its kind's close function.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }
  hid_t release() {
    const hid_t i = id_;
    id_ = -1;
    return i;
  }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

const char* TypeName(H5T_class_t c) {
  switch (c) {
    case H5T_INTEGER:
      return "integer";
    case H5T_FLOAT:
      return "floating point";
    case H5T_STRING:
      return "string";
    case H5T_COMPOUND:
      return "compound";
    case H5T_ARRAY:
      return "array";
    default:
      return "non-numeric";
  }
}

class Hdf5ViewFeatures final : public ViewFeatures {
 public:
  static Result<std::unique_ptr<ViewFeatures>> Open(const std::string& path) {
    QuietHdf5();
    std::error_code ec;
    const auto file_size = std::filesystem::file_size(path, ec);
    if (ec) return Status::NotFound(path + ": cannot open the feature file: " + ec.message());
    ATENA_RETURN_IF_ERROR(ProbeInChild(path, file_size));
    std::lock_guard<std::mutex> lock(Hdf5Lock());
    ATENA_ASSIGN_OR_RETURN(auto f, OpenLocked(path, file_size));
    return std::unique_ptr<ViewFeatures>(std::move(f));
  }

  // The structural pass (superblock, root group, every dataset's header) run first in a child
  // process, watched: libhdf5 1.10 can loop allocating without end, or crash, on a damaged file
  // (the features fuzz harness found a file that grows a process to 24 GB in 50 s). A child that
  // dies, passes kProbeMiB of resident memory or kProbeSeconds refuses the file; one that ends
  // either way leaves the answer to the same pass here, which then behaves as it did there.
  static constexpr double kProbeMiB = 2048, kProbeSeconds = 300;
  static Status ProbeInChild(const std::string& path, uintmax_t file_size) {
    pid_t pid;
    {
      // No thread of ours is inside libhdf5 while its state is copied into the child.
      std::lock_guard<std::mutex> lock(Hdf5Lock());
      pid = ::fork();
      if (pid == 0) {
        auto f = OpenLocked(path, file_size);  // the child's copy of the lock is held: not taken again
        ::_exit(f.ok() ? 0 : 1);               // no destructors, no atexit handlers of the parent's
      }
    }
    if (pid < 0)
      return Status::IoError(path + ": cannot start the HDF5 check (fork: " + std::strerror(errno) + ")");
    const auto start = std::chrono::steady_clock::now();
    const std::string status_file = "/proc/" + std::to_string(pid) + "/status";
    for (;;) {
      int st = 0;
      const pid_t r = ::waitpid(pid, &st, WNOHANG);
      if (r == pid) {
        if (WIFEXITED(st)) return Status::Ok();
        return Status::Corruption(path + ": libhdf5 crashed reading the file's structure (signal " +
                                  std::to_string(WIFSIGNALED(st) ? WTERMSIG(st) : 0) + "): a damaged file");
      }
      if (r < 0 && errno != EINTR) return Status::IoError(path + ": the HDF5 check was lost (waitpid)");
      std::string why;
      if (ResidentMiB(status_file) > kProbeMiB) {
        why = "needed more than " + std::to_string(static_cast<int>(kProbeMiB)) + " MiB";
      } else if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >
                 kProbeSeconds) {
        why = "did not finish in " + std::to_string(static_cast<int>(kProbeSeconds)) + " s";
      }
      if (!why.empty()) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, nullptr, 0);
        return Status::Corruption(path + ": libhdf5 " + why +
                                  " to read the file's structure: a damaged file");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  static double ResidentMiB(const std::string& status_file) {
    std::ifstream in(status_file);
    for (std::string line; std::getline(in, line);)
      if (line.rfind("VmRSS:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
    return 0;
  }

  // REQUIRES: Hdf5Lock() held (or, in the probe's child, held by the fork).
  static Result<std::unique_ptr<Hdf5ViewFeatures>> OpenLocked(const std::string& path, uintmax_t file_size) {
    if (H5Fis_hdf5(path.c_str()) <= 0)
      return Status::Corruption(path + ": not an HDF5 file (or its superblock is damaged)");
    Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (!file.ok()) return Status::Corruption(path + ": HDF5 cannot open it (a truncated or damaged file?)");
    std::unique_ptr<Hdf5ViewFeatures> f(new Hdf5ViewFeatures(path));
    H5G_info_t info;
    if (H5Gget_info(file.get(), &info) < 0)
      return Status::Corruption(path + ": the root group cannot be read (a truncated file?)");
    // The count is the file's word: a damaged one can claim 2^64 entries.
    f->index_.reserve(std::min<hsize_t>(info.nlinks, 1u << 20));
    for (hsize_t i = 0; i < info.nlinks; ++i) {
      const ssize_t len =
          H5Lget_name_by_idx(file.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
      if (len <= 0 || len > 4096)
        return Status::Corruption(path + ": entry " + std::to_string(i) + " has no readable name");
      std::string name(static_cast<size_t>(len), '\0');
      H5Lget_name_by_idx(file.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size() + 1,
                         H5P_DEFAULT);
      ATENA_RETURN_IF_ERROR(f->Index(file.get(), name, file_size));
    }
    if (f->index_.empty()) return Status::Corruption(path + ": no feature datasets in the root group");
    f->file_ = file.release();
    return f;
  }

  Status Read(const std::string& scan, const std::string& vp, std::vector<float>* out) const override {
    const std::string key = Key(scan, vp);
    if (index_.count(key) == 0) return Status::NotFound(path_ + ": no features for viewpoint " + key);
    const size_t n = static_cast<size_t>(kViews) * static_cast<size_t>(dim_);
    out->resize(n);
    {
      std::lock_guard<std::mutex> lock(Hdf5Lock());
      Handle ds(H5Dopen2(file_, key.c_str(), H5P_DEFAULT), H5Dclose);
      // H5T_NATIVE_FLOAT as the memory type: HDF5 converts float16/float64 storage on the way.
      if (!ds.ok() || H5Dread(ds.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, out->data()) < 0)
        return Status::Corruption(path_ + ": " + key + ": the dataset cannot be read (a truncated file?)");
    }
    return CheckFinite(key, *out);
  }

  ~Hdf5ViewFeatures() override {
    if (file_ >= 0) {
      std::lock_guard<std::mutex> lock(Hdf5Lock());
      H5Fclose(file_);
    }
  }

 private:
  explicit Hdf5ViewFeatures(std::string path) : ViewFeatures(std::move(path)) {}

  // Checks one root entry without reading its values: a dataset, rank 2, kViews × D with the file's
  // D, a floating-point type, and (when stored contiguously) its bytes inside the file.
  Status Index(hid_t file, const std::string& name, uintmax_t file_size) {
    const std::string at = path_ + ": " + name;
    H5O_info_t oinfo;
    if (H5Oget_info_by_name(file, name.c_str(), &oinfo, H5P_DEFAULT) < 0)
      return Status::Corruption(at + ": cannot be read (a truncated file?)");
    if (oinfo.type != H5O_TYPE_DATASET)
      return Status::Corruption(at + ": not a dataset (expected one 36 × D dataset per <scan>_<viewpoint>)");
    Handle ds(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.ok()) return Status::Corruption(at + ": cannot be opened (a truncated file?)");
    Handle type(H5Dget_type(ds.get()), H5Tclose);
    Handle space(H5Dget_space(ds.get()), H5Sclose);
    if (!type.ok() || !space.ok()) return Status::Corruption(at + ": type or shape unreadable");
    const H5T_class_t cls = H5Tget_class(type.get());
    if (cls != H5T_FLOAT)
      return Status::Corruption(at + ": holds " + TypeName(cls) + " values; expected float32");
    const int rank = H5Sget_simple_extent_ndims(space.get());
    hsize_t dims[2] = {0, 0};
    if (rank != 2 || H5Sget_simple_extent_dims(space.get(), dims, nullptr) != 2)
      return Status::Corruption(at + ": rank " + std::to_string(rank) + "; expected " +
                                std::to_string(kViews) + " × D");
    if (dims[0] != static_cast<hsize_t>(kViews) || dims[1] < 1 || dims[1] > (1u << 20))
      return Status::Corruption(at + ": shape " + std::to_string(dims[0]) + " × " + std::to_string(dims[1]) +
                                "; expected " + std::to_string(kViews) + " × D");
    const int d = static_cast<int>(dims[1]);
    if (dim_ == 0) dim_ = d;
    if (d != dim_)
      return Status::Corruption(at + ": " + std::to_string(kViews) + " × " + std::to_string(d) +
                                "; the file's other datasets are " + std::to_string(kViews) + " × " +
                                std::to_string(dim_));
    const size_t value_size = H5Tget_size(type.get());
    if (value_size != 2 && value_size != 4 && value_size != 8)
      return Status::Corruption(at + ": " + std::to_string(value_size * 8) + "-bit floats; expected float32");
    // libhdf5 1.10 trusts a compact or contiguous dataset's stored size when it reads: a file whose
    // size disagrees with the shape makes H5Dread copy past its own buffer (found by the features
    // fuzz harness). So the two must agree before any read; virtual datasets (other files) are
    // not read at all.
    Handle plist(H5Dget_create_plist(ds.get()), H5Pclose);
    const H5D_layout_t layout = plist.ok() ? H5Pget_layout(plist.get()) : H5D_LAYOUT_ERROR;
    const hsize_t bytes = H5Dget_storage_size(ds.get());
    const hsize_t want = static_cast<hsize_t>(kViews) * dims[1] * value_size;
    if (layout != H5D_COMPACT && layout != H5D_CONTIGUOUS && layout != H5D_CHUNKED)
      return Status::Corruption(
          at + ": a virtual or unreadable storage layout (expected the values in this file)");
    if (layout == H5D_CHUNKED) {
      const int filters = H5Pget_nfilters(plist.get());
      for (int i = 0; i < filters; ++i) {
        unsigned flags = 0, config = 0;
        size_t nvalues = 0;
        const H5Z_filter_t id = H5Pget_filter2(plist.get(), static_cast<unsigned>(i), &flags, &nvalues,
                                               nullptr, 0, nullptr, &config);
        if (id != H5Z_FILTER_DEFLATE && id != H5Z_FILTER_SHUFFLE && id != H5Z_FILTER_FLETCHER32 &&
            id != H5Z_FILTER_NBIT && id != H5Z_FILTER_SCALEOFFSET)
          return Status::Corruption(at + ": compressed with filter " + std::to_string(id) +
                                    ", which is not one of libhdf5's own (deflate, shuffle, fletcher32, "
                                    "nbit, scaleoffset); plugins are not loaded");
      }
    }
    if (layout != H5D_CHUNKED && bytes != want)
      return Status::Corruption(at + ": stores " + std::to_string(bytes) + " bytes; its shape needs " +
                                std::to_string(want) + " (a damaged or truncated file)");
    // A contiguous dataset's bytes have a known place: one past the end of the file is a
    // truncated file, found here rather than at the first read.
    const haddr_t offset = H5Dget_offset(ds.get());
    if (offset != HADDR_UNDEF && offset + bytes > file_size)
      return Status::Corruption(at + ": its values end at byte " + std::to_string(offset + bytes) +
                                ", past the file's " + std::to_string(file_size) + " (a truncated file)");
    if (!index_.emplace(name, Where{offset == HADDR_UNDEF ? 0 : offset, bytes}).second)
      return Status::Corruption(at + ": listed twice");
    return Status::Ok();
  }

  hid_t file_ = -1;
};

}  // namespace

Result<std::unique_ptr<ViewFeatures>> OpenHdf5ViewFeatures(const std::string& path) {
  return Hdf5ViewFeatures::Open(path);
}

Result<std::unique_ptr<Hdf5FeatureWriter>> Hdf5FeatureWriter::Create(const std::string& path, int dim) {
  if (dim < 1) return Status::InvalidArgument("feature dimension must be >= 1, got " + std::to_string(dim));
  QuietHdf5();
  std::unique_ptr<Hdf5FeatureWriter> w(new Hdf5FeatureWriter(path, dim));
  const std::string tmp = path + ".tmp";
  std::lock_guard<std::mutex> lock(Hdf5Lock());
  // libhdf5 stamps every object header with the time it was made unless told not to; the same
  // records must give the same bytes (the embedded world's files are byte-identical per seed).
  Handle fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
  H5Pset_obj_track_times(fcpl.get(), false);
  w->file_ = H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, fcpl.get(), H5P_DEFAULT);
  if (w->file_ < 0) return Status::IoError("cannot create " + tmp);
  const hsize_t dims[2] = {static_cast<hsize_t>(ViewFeatures::kViews), static_cast<hsize_t>(dim)};
  w->space_ = H5Screate_simple(2, dims, nullptr);
  if (w->space_ < 0) return Status::Internal("HDF5 cannot make a 36 × " + std::to_string(dim) + " dataspace");
  return w;
}

Hdf5FeatureWriter::~Hdf5FeatureWriter() {
  if (file_ < 0 && space_ < 0) return;
  {
    std::lock_guard<std::mutex> lock(Hdf5Lock());
    if (space_ >= 0) H5Sclose(space_);
    if (file_ >= 0) H5Fclose(file_);
  }
  std::remove((path_ + ".tmp").c_str());
}

Status Hdf5FeatureWriter::Add(const ViewFeatureRecord& r) {
  if (file_ < 0) return Status::FailedPrecondition(path_ + ": the writer is finished");
  const std::string key = ViewFeatures::Key(r.scan, r.viewpoint);
  if (r.values.size() != static_cast<size_t>(ViewFeatures::kViews) * static_cast<size_t>(dim_))
    return Status::InvalidArgument(key + ": " + std::to_string(r.values.size()) + " values, expected " +
                                   std::to_string(ViewFeatures::kViews) + " × " + std::to_string(dim_));
  for (const std::string* id : {&r.scan, &r.viewpoint})
    if (id->empty() || id->find_first_of("/\r\n") != std::string::npos || *id == ".")
      return Status::InvalidArgument("feature record id '" + *id + "' is empty or holds a '/' or newline");
  std::lock_guard<std::mutex> lock(Hdf5Lock());
  if (H5Lexists(file_, key.c_str(), H5P_DEFAULT) > 0) return Status::InvalidArgument(key + ": given twice");
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  H5Pset_obj_track_times(dcpl.get(), false);
  Handle ds(H5Dcreate2(file_, key.c_str(), H5T_IEEE_F32LE, space_, H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
            H5Dclose);
  if (!ds.ok() || H5Dwrite(ds.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, r.values.data()) < 0)
    return Status::IoError("writing " + key + " to " + path_ + ".tmp failed");
  return Status::Ok();
}

Status Hdf5FeatureWriter::Finish() {
  if (file_ < 0) return Status::FailedPrecondition(path_ + ": the writer is finished");
  herr_t closed;
  {
    std::lock_guard<std::mutex> lock(Hdf5Lock());
    H5Sclose(space_);
    space_ = -1;
    closed = H5Fclose(file_);
    file_ = -1;
  }
  const std::string tmp = path_ + ".tmp";
  if (closed < 0) {
    std::remove(tmp.c_str());
    return Status::IoError("closing " + tmp + " failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path_, ec);
  if (ec) return Status::IoError("cannot rename " + tmp + " to " + path_ + ": " + ec.message());
  return Status::Ok();
}

Status WriteViewFeaturesHdf5(const std::string& path, const std::vector<ViewFeatureRecord>& records,
                             int dim) {
  ATENA_ASSIGN_OR_RETURN(auto w, Hdf5FeatureWriter::Create(path, dim));
  for (const auto& r : records) ATENA_RETURN_IF_ERROR(w->Add(r));
  return w->Finish();
}

}  // namespace atena
