# GRIB forecasts -> the simulator's atmosphere (`bdisp predict --forecast`): the one place where the
# ingest stage (ecCodes) meets the model, so that bdisp::model and its benchmarks link no ecCodes.
add_library(bdisp_forecast forecast_profiles.cpp)
add_library(bdisp::forecast ALIAS bdisp_forecast)
bdisp_folder_headers(bdisp_forecast forecast)
target_link_libraries(bdisp_forecast PUBLIC bdisp::model bdisp::ingest PRIVATE fmt::fmt)
