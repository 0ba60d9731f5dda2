//! peri-vtk: output for ParaView and for people.
//!
//! Will hold VTK XML UnstructuredGrid frames and `.pvd` series (through vtkio), CSV
//! histories, the per-impact table and the run summary (issue "Output").

pub use peri_core::Observables;
