//! `flexsweep devices`: GPU adapters and the features and limits that matter to the engine.

pub fn cmd_devices() -> super::CmdResult {
    let adapters = flexsweep::gpu::list_adapters();
    if adapters.is_empty() {
        outln!("no GPU adapter found; flexsweep will use the CPU backend");
        return Ok(());
    }
    for (i, a) in adapters.iter().enumerate() {
        outln!("[{i}] {} ({}, {})", a.name, a.backend, a.device_type);
        outln!("    driver: {}", a.driver);
        outln!(
            "    SHADER_F64: {}",
            if a.shader_f64 {
                "yes (f64 kernels)"
            } else {
                "no (f32 kernels only)"
            }
        );
        outln!(
            "    max storage buffer binding: {} MiB",
            a.max_storage_buffer_binding_size >> 20
        );
        outln!("    max buffer size: {} MiB", a.max_buffer_size >> 20);
        outln!(
            "    max workgroups per dimension: {}",
            a.max_compute_workgroups_per_dimension
        );
        outln!(
            "    max storage buffers per stage: {}",
            a.max_storage_buffers_per_shader_stage
        );
    }
    outln!("--backend gpu uses the first (set FLEXSWEEP_ADAPTER=<part of a name> to choose); --backend auto uses it only when it is a hardware GPU (device type other than Cpu), else the CPU backend");
    Ok(())
}
