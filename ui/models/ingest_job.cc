#include "ui/models/ingest_job.h"

#include <lcm/lcm-cpp.hpp>

#include <filesystem>

#include "core/pipeline/controller.h"
#include "core/util/error.h"

namespace vical::ui {

IngestJob::IngestJob(PluginRegistry* registry, std::string profile_path, std::string out_dir, QObject* parent)
    : QObject(parent), registry_(registry), profile_path_(std::move(profile_path)), out_dir_(std::move(out_dir)) {}

IngestJob::~IngestJob() {
  Stop();
  Wait();
}

void IngestJob::Start() {
  if (running_) VICAL_THROW("an ingest session is running already");
  if (out_dir_.empty()) VICAL_THROW("no output folder given");
  if (std::filesystem::exists(out_dir_)) VICAL_THROW(out_dir_ << ": exists already; choose a new output folder");
  profile_ = CheckProfile(profile_path_, registry_);
  lcm_ = std::make_unique<lcm::LCM>(profile_.ingest.url);
  if (!lcm_->good()) VICAL_THROW(profile_path_ << ": ingest.url: LCM cannot open '" << profile_.ingest.url << "'");
  session_ = std::make_unique<IngestSession>(profile_, *registry_, out_dir_);
  stop_ = false;
  running_ = true;
  thread_ = std::thread([this] {
    try {
      const IngestResult r = session_->Run(lcm_.get(), &stop_, [this](const IngestStatus& s) {
        {
          std::lock_guard<std::mutex> lock(mutex_);
          status_ = s;
        }
        emit StatusChanged();
      });
      {
        std::lock_guard<std::mutex> lock(mutex_);
        status_ = r.status;
      }
      running_ = false;
      emit StatusChanged();
      emit Finished(QString::fromStdString(r.log_path), QString::fromStdString(r.stop_reason));
    } catch (const std::exception& e) {
      running_ = false;
      emit Failed(QString::fromStdString(e.what()));
    }
  });
}

void IngestJob::Stop() { stop_ = true; }

void IngestJob::Wait() {
  if (thread_.joinable()) thread_.join();
}

bool IngestJob::Listening() const { return session_ && session_->Listening(); }

IngestStatus IngestJob::LatestStatus() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

}  // namespace vical::ui
