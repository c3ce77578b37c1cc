"""rclpy adapters: one module per node. Only this package imports rclpy."""
