#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    clothc_fuzzing::run(clothc_fuzzing::Target::Wif, data);
});
