# Bare-metal Cortex-M7 with the double-precision FPU (fpv5-d16), hard float, Thumb.
# Builds lib/ and firmware_iface/ only, plus the minimal firmware image of firmware_iface/cortex_m7:
#   cmake -S . -B build-m7 -DCMAKE_TOOLCHAIN_FILE=toolchains/arm-none-eabi-cortex-m7.cmake -DSEAMSTREAM_HOST=OFF
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR cortex-m7)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
set(SEAMSTREAM_MCU_FLAGS "-mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb -ffunction-sections -fdata-sections -fcallgraph-info=su")
set(CMAKE_C_FLAGS_INIT "${SEAMSTREAM_MCU_FLAGS}")
set(CMAKE_CXX_FLAGS_INIT "${SEAMSTREAM_MCU_FLAGS} -fno-exceptions -fno-rtti -fno-threadsafe-statics")
set(CMAKE_EXE_LINKER_FLAGS_INIT "--specs=nano.specs -nostartfiles -Wl,--gc-sections")
set(SEAMSTREAM_BARE_METAL ON)
