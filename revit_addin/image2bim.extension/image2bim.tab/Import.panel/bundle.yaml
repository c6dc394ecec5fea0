title: Import
