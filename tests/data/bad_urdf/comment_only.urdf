<?xml version="1.0"?>
<!-- a robot would go here -->
