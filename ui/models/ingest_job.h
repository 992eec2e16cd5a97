#pragma once
// A live ingest session (the LCM plugin's IngestSession, what `vical ingest` runs) on a worker
// thread: the latest status is kept for the UI thread (StatusChanged, then LatestStatus), Stop ends
// the reception and Finished gives the recorded log, which the workbench then calibrates.
#include <QObject>
#include <QString>
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "core/pipeline/profile.h"
#include "core/pipeline/registry.h"
#include "plugins/lcm/ingest.h"

namespace lcm {
class LCM;
}

namespace vical::ui {

class IngestJob : public QObject {
  Q_OBJECT
 public:
  // `profile_path`: the ingest profile (its rig YAML files, ingest.url and targets); `out_dir`:
  // where the log and the YAML files go (it must not exist yet). `registry` must outlive the job.
  IngestJob(PluginRegistry* registry, std::string profile_path, std::string out_dir, QObject* parent = nullptr);
  ~IngestJob() override;  // stops and waits

  void Start();  // throws vical::Error naming the profile, the folder or the LCM URL
  void Stop();   // Finished follows once the session ended
  void Wait();
  bool Running() const { return running_; }
  bool Listening() const;
  IngestStatus LatestStatus() const;
  const Profile& GetProfile() const { return profile_; }
  // The session's LCM instance: a publisher in the same process (memq://) sends through it.
  lcm::LCM* Lcm() { return lcm_.get(); }

 signals:
  void StatusChanged();
  void Finished(QString log_path, QString reason);
  void Failed(QString message);

 private:
  PluginRegistry* registry_;
  std::string profile_path_, out_dir_;
  Profile profile_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<IngestSession> session_;
  mutable std::mutex mutex_;
  IngestStatus status_;
  std::atomic<bool> stop_{false}, running_{false};
  std::thread thread_;
};

}  // namespace vical::ui
