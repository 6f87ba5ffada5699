//! What the msgs tests that open ports share.

/// Removes run `.0`'s iceoryx2 files when the test ends, also by a panic.
pub struct Files(pub String);

impl Drop for Files {
    fn drop(&mut self) {
        msgs::ipc::remove_run_files(&self.0);
    }
}
