//! `flexsweep devices`: GPU adapters and the features and limits that matter to the engine.

pub fn cmd_devices() -> super::CmdResult {
    let adapters = flexsweep::gpu::list_adapters();
    if adapters.is_empty() {
        println!("no GPU adapter found; flexsweep will use the CPU backend");
        return Ok(());
    }
    for (i, a) in adapters.iter().enumerate() {
        println!("[{i}] {} ({}, {})", a.name, a.backend, a.device_type);
        println!("    driver: {}", a.driver);
        println!(
            "    SHADER_F64: {}",
            if a.shader_f64 {
                "yes (f64 kernels)"
            } else {
                "no (f32 kernels only)"
            }
        );
        println!(
            "    max storage buffer binding: {} MiB",
            a.max_storage_buffer_binding_size >> 20
        );
        println!("    max buffer size: {} MiB", a.max_buffer_size >> 20);
        println!(
            "    max workgroups per dimension: {}",
            a.max_compute_workgroups_per_dimension
        );
        println!(
            "    max storage buffers per stage: {}",
            a.max_storage_buffers_per_shader_stage
        );
    }
    println!("--backend gpu uses the first (set FLEXSWEEP_ADAPTER=<part of a name> to choose); --backend auto uses it only when it is a hardware GPU (device type other than Cpu), else the CPU backend");
    Ok(())
}
