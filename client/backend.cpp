#include "client/backend.hpp"

namespace metaroom::client {

namespace {

class DbBackend final : public Backend {
 public:
  explicit DbBackend(const std::string& path)
      : store_(storage::Store::open_read_only(path)), engine_(store_) {}
  query::QueryResult query(const std::string& kind, const nlohmann::json& params) override {
    return engine_.run(kind, params);
  }

 private:
  storage::Store store_;
  query::QueryEngine engine_;
};

}  // namespace

std::unique_ptr<Backend> open_db_backend(const std::string& path) {
  return std::make_unique<DbBackend>(path);
}

}  // namespace metaroom::client
