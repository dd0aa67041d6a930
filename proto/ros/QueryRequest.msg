# Query API request; /metaroom/query_requests.
string client_id
uint64 request_id
string kind
string params_json
